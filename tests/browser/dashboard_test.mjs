// The operator's dashboard in a real browser (docs/dashboard.md): Debian's Chromium, headless,
// driven by playwright-core (web/package.json; no browser is downloaded), against the page a
// live `packetgrid hil` run of paper-mpc serves. Run by ctest:
//   node --test tests/browser/dashboard_test.mjs   (PACKETGRID_BIN = the packetgrid binary)
import {test, before, after} from "node:test";
import assert from "node:assert/strict";
import {spawn} from "node:child_process";
import {createRequire} from "node:module";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import {fileURLToPath} from "node:url";

const source = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "..", "..");
const {chromium} = createRequire(path.join(source, "web", "package.json"))("playwright-core");
const bin = process.env.PACKETGRID_BIN || path.join(source, "build", "bin", "packetgrid");
const chromiumBin = process.env.PACKETGRID_CHROMIUM || "/usr/bin/chromium";

const work = fs.mkdtempSync(path.join(os.tmpdir(), "pg-browser-"));
const operatorFile = path.join(work, "operator.token");
const viewerFile = path.join(work, "viewer.token");
const out = path.join(work, "out");
let port = 0;
let origin = "";
let hil = null;
let hilLog = "";
let hilExit = null;
let browser = null;

// The poll's period in until(), never a wait for something to happen.
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// Polls f until it gives a truthy value. The deadline only bounds a hang: a machine busy
// with other work must not fail the test.
async function until(what, f, timeoutMs = 180000) {
  const t0 = Date.now();
  for (;;) {
    const v = await f().catch(() => undefined);
    if (v) return v;
    if (Date.now() - t0 > timeoutMs) throw new Error(`timed out waiting for ${what}\n${hilLog}`);
    await sleep(200);
  }
}

async function apiState() {
  const token = fs.readFileSync(operatorFile, "utf8").trim();
  const r = await fetch(origin + "/api/state", {headers: {Authorization: "Bearer " + token}});
  return r.json();
}

// A fresh browser context (its own cookies) with a log of every request it makes.
async function openPage() {
  const context = await browser.newContext({viewport: {width: 1280, height: 800},
                                            acceptDownloads: true});
  const requests = [];
  context.on("request", (r) => requests.push(r.url()));
  const page = await context.newPage();
  page.on("websocket", (w) => requests.push(w.url()));
  const errors = [];
  page.on("pageerror", (e) => errors.push(e.message));
  await page.goto(origin + "/");
  return {context, page, requests, errors};
}

async function signIn(page, file) {
  await page.fill("#token", fs.readFileSync(file, "utf8").trim());
  await page.click("#signin button[type=submit]");
  await page.waitForSelector("#views:not([hidden])");
  assert.equal(await page.inputValue("#token"), "", "the token field is emptied");
}

const points = (page, index) =>
  page.evaluate((i) => Number(document.querySelectorAll(".chart")[i].dataset.points || 0), index);

before(async () => {
  // paper-mpc paced at 4x real time for 8 minutes of its hour: about two minutes of wall time,
  // 10,500 emulated devices and the 10 ms grid as in the paper's HIL run. hil picks the
  // server's port and prints the dashboard's URL.
  hil = spawn(bin, ["hil", path.join(source, "scenarios", "paper-mpc.toml"), "--out", out,
                    "--speed", "4", "--set", "duration_s=480", "--dashboard",
                    "--operator-token-file", operatorFile,
                    "--viewer-token-file", viewerFile], {stdio: ["ignore", "pipe", "pipe"]});
  hil.stdout.on("data", (d) => { hilLog += d; });
  hil.stderr.on("data", (d) => { hilLog += d; });
  hil.on("exit", (code) => { hilExit = code; });
  const url = await until("the dashboard's URL",
                          async () => hilLog.match(/dashboard: open (http:\/\/127\.0\.0\.1:(\d+))\//));
  origin = url[1];
  port = Number(url[2]);
  await until("the grid process", async () => hilLog.includes("grid process running"));
  // launch() starts Chromium on a fresh temporary profile (its own user-data-dir, removed at
  // close); each test's context has its own cookies.
  browser = await chromium.launch({
    executablePath: chromiumBin, headless: true,
    args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", "--no-first-run"]});
});

after(async () => {
  if (browser) await browser.close();
  if (hil && hilExit === null) hil.kill("SIGTERM");
  fs.rmSync(work, {recursive: true, force: true});
});

test("the plots receive the grid's samples and the page shows the server's power", async () => {
  const {context, page, requests, errors} = await openPage();
  await signIn(page, operatorFile);
  await until("the first grid samples", async () => (await points(page, 0)) > 0);
  // Counted, not timed: 50 more samples reach the frequency plot (the grid sends 20 a
  // second; the rate a page keeps up is bench/dashboard_lateness.sh's to measure).
  const before = await points(page, 0);
  await until("50 more samples", async () => (await points(page, 0)) - before >= 50);
  // The page's table shows what the server says: five times, a value it shows, different
  // from the last one matched, is within 0.1 MW of /api/state read right after it (the
  // table is refreshed twice a second from frames 100 ms apart; a stale or wrong table never
  // matches five changing values).
  const matched = [];
  for (let i = 0; i < 5; i++) {
    await until(`the page's power matching the server's (${matched.length} so far)`, async () => {
      const shown = Number(await page.textContent('[data-key="pem.p_mw"]'));
      const p = (await apiState()).vpp.pem.p_mw;
      if (Math.abs(shown - p) > 0.1 || shown === matched[matched.length - 1]) return false;
      matched.push(shown);
      return true;
    });
  }
  // Nothing but the server itself: the page, its assets, its API and its stream.
  const elsewhere = requests.filter((u) => !u.startsWith(origin + "/") &&
                                           !u.startsWith(`ws://127.0.0.1:${port}/`));
  assert.deepEqual(elsewhere, [], "requests to other hosts");
  assert.ok(requests.some((u) => u === `ws://127.0.0.1:${port}/ws/ui`), "the live stream");
  assert.deepEqual(errors, [], "script errors");
  await page.screenshot({path: path.join(work, "dashboard.png")});
  await context.close();
});

test("an operator switches the controller to AGC and sees the acknowledgement", async () => {
  const {context, page} = await openPage();
  await signIn(page, operatorFile);
  await until("the controller badge", async () =>
    (await page.textContent("#controller")).includes("MPC"));
  await page.click("#to-agc");
  await until("the server's acknowledgement", async () =>
    (await page.textContent("#ack")).includes("switch to AGC: accepted by the server"));
  // The engine applied it: its event log, streamed back, says so.
  await until("the engine's event", async () =>
    (await page.textContent("#events")).match(/operator \{"command":"controller","controller":"agc"\} applied/));
  await until("the controller badge", async () =>
    (await page.textContent("#controller")).includes("AGC"));
  // Bad input: a value out of range, a malformed and an oversize message, each refused with
  // the reason on the page.
  await page.selectOption("#agc-area", "int");
  await page.fill("#agc-ki", "-5");
  await page.click("#agc-form button");
  await until("the refusal of a bad gain", async () =>
    (await page.textContent("#ack")).match(/refused: .*ki_per_s/));
  await page.evaluate(() => ws.send("{not json"));
  await until("the refusal of a malformed message", async () =>
    (await page.textContent("#ack")).includes("refused: a UI message is a JSON object"));
  const closed = page.evaluate(() => new Promise((resolve) => {
    ws.addEventListener("close", (e) => resolve(e.code));
    ws.send("x".repeat(5000));
  }));
  assert.equal(await closed, 1009, "the close code of an oversize message");
  await until("the close of an oversize message", async () =>
    (await page.textContent("#events")).includes("over the server's 4 KB limit"));
  await until("the stream back", async () => (await page.textContent("#status")) === "live");
  // The visible window as CSV, with units in the column names.
  await until("100 samples", async () => (await points(page, 0)) >= 100);
  const [download] = await Promise.all([page.waitForEvent("download"), page.click("#export")]);
  const csv = fs.readFileSync(await download.path(), "utf8").trim().split("\n");
  const head = csv[0].split(",");
  for (const key of ["t_s", "f_coi_hz", "vpp_pem_p_mw", "vpp_battery_soc",
                     "vpp_pem_devices_online"])
    assert.ok(head.includes(key), `CSV column ${key}: ${csv[0]}`);
  assert.ok(csv.length > 100, `CSV rows: ${csv.length}`);
  const t = csv.slice(1).map((line) => Number(line.split(",")[0]));
  assert.ok(t[t.length - 1] - t[0] <= 900, "the rows lie within the visible window");
  await context.close();
});

test("a viewer sees everything and the server refuses what it tries to change", async () => {
  const {context, page} = await openPage();
  // Signed out, the API refuses even a request made from the page.
  assert.equal(await page.evaluate(async () =>
    (await fetch("/api/control", {method: "POST", body: '{"command":"controller","controller":"mpc"}'})).status), 401);
  await signIn(page, viewerFile);
  assert.equal(await page.isVisible("#readonly"), true);
  assert.equal(await page.isDisabled("#to-mpc"), true);
  await until("a live frame", async () => (await page.textContent("#status")) === "live");
  // Not only hidden: with the button enabled again, the server refuses and says why.
  await page.evaluate(() => { document.getElementById("to-mpc").disabled = false; });
  await page.click("#to-mpc");
  await until("the refusal", async () =>
    (await page.textContent("#ack")).includes("refused: signed in as a viewer"));
  const status = await page.evaluate(async () => (await fetch("/api/control", {
    method: "POST", headers: {"Content-Type": "application/json"},
    body: '{"command":"controller","controller":"mpc"}'})).status);
  assert.equal(status, 403);
  await context.close();
});

test("a stale session steers nothing and the page says to sign in again", async () => {
  const {context, page} = await openPage();
  await signIn(page, operatorFile);
  await until("a live frame", async () => (await page.textContent("#status")) === "live");
  // Signed out behind the page's back (another tab): the open stream no longer steers. The
  // server closes such a stream within a tick of its frames, so the command is either refused
  // on the stream or finds the page already signed out; either way the page says to sign in
  // again.
  await page.evaluate(async () => { await fetch("/api/session", {method: "DELETE"}); });
  await page.click("#to-mpc", {timeout: 5000}).catch(() => {});
  await until("the page saying to sign in again", async () =>
    (await page.textContent("#ack")).includes("the session has expired") ||
    (await page.textContent("#signin-error")).includes("sign in again"));
  await context.close();
});

test("the run took the operator's command and finished", async () => {
  await until("hil's end", async () => hilExit !== null, 400000);
  assert.equal(hilExit, 0, hilLog);
  const summary = JSON.parse(fs.readFileSync(path.join(out, "summary.json"), "utf8"));
  const applied = summary.events.filter((e) => e.kind === "operator" && e.applied &&
                                               e.command.controller === "agc");
  assert.equal(applied.length, 1, JSON.stringify(summary.events));
});
