// One dashboard open in headless Chromium for a benchmark (bench/dashboard_lateness.sh): signs
// in to the page at URL with the token in TOKEN_FILE and keeps it open, redrawing, until
// killed; prints how many grid samples its plots received.
//   node bench/dashboard_viewer.mjs URL TOKEN_FILE
import {createRequire} from "node:module";
import fs from "node:fs";
import path from "node:path";
import {fileURLToPath} from "node:url";

const source = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "..");
const {chromium} = createRequire(path.join(source, "web", "package.json"))("playwright-core");
const [url, tokenFile] = process.argv.slice(2);
const browser = await chromium.launch({
  executablePath: process.env.PACKETGRID_CHROMIUM || "/usr/bin/chromium", headless: true,
  args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run"]});
const page = await browser.newPage({viewport: {width: 1280, height: 800}});
for (;;) {
  try {
    await page.goto(url);
    break;
  } catch (e) {
    await new Promise((r) => setTimeout(r, 500));
  }
}
await page.fill("#token", fs.readFileSync(tokenFile, "utf8").trim());
await page.click("#signin button[type=submit]");
// The count as last read (reading it at SIGTERM would race the browser's own shutdown).
let samples = 0;
setInterval(async () => {
  const n = await page.evaluate(() => document.querySelector(".chart").dataset.points)
    .catch(() => undefined);
  if (n !== undefined) samples = Number(n);
}, 1000);
const report = () => {
  console.log(JSON.stringify({grid_samples: samples}));
  process.exit(0);  // the browser goes with this process
};
process.on("SIGTERM", report);
process.on("SIGINT", report);
