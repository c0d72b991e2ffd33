// SPDX-License-Identifier: MIT
#include "packetgrid/net/nats_connection.hpp"

#include <fmt/format.h>
#include <nats/nats.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <mutex>
#include <vector>

#include "packetgrid/core/options.hpp"

namespace packetgrid::net {

namespace {

std::int64_t to_ms(double s) {
    return static_cast<std::int64_t>(s * 1e3 + 0.5);
}

// libnats's own words for a failure, with the calling thread's last error if it has one.
std::string nats_text(natsStatus s) {
    const char* last = nats_GetLastError(nullptr);
    return last != nullptr && *last != '\0' ? fmt::format("{} ({})", natsStatus_GetText(s), last)
                                            : std::string(natsStatus_GetText(s));
}

std::vector<std::string> split_urls(const std::string& urls) {
    std::vector<std::string> out;
    std::size_t start = 0;
    while (start <= urls.size()) {
        const std::size_t comma = std::min(urls.find(',', start), urls.size());
        if (comma > start) out.push_back(urls.substr(start, comma - start));
        start = comma + 1;
    }
    return out;
}

// The host of "scheme://[user[:password]@]host[:port]" ("[::1]" without its brackets).
std::string url_host(const std::string& url) {
    std::size_t start = url.find("://");
    start = start == std::string::npos ? 0 : start + 3;
    const std::size_t at = url.find('@', start);
    if (at != std::string::npos) start = at + 1;
    if (start < url.size() && url[start] == '[') {
        const std::size_t close = url.find(']', start);
        return url.substr(start + 1, close == std::string::npos ? close : close - start - 1);
    }
    return url.substr(start, url.find_first_of(":/", start) - start);
}

// localhost, ::1, or a numeric IPv4 address in 127.0.0.0/8 (not a name that merely starts
// with "127.").
bool is_loopback_host(const std::string& host) {
    if (host == "localhost" || host == "::1") return true;
    {
        unsigned a = 0, b = 0, c = 0, d = 0;
        char extra = 0;
        if (std::sscanf(host.c_str(), "%u.%u.%u.%u%c", &a, &b, &c, &d, &extra) != 4) return false;
        return a == 127 && b < 256 && c < 256 && d < 256;
    }
}

}  // namespace

bool is_safe_broker_url(const std::string& urls) {
    // One scheme for the whole list: libnats takes TLS for every server or for none.
    const std::vector<std::string> list = split_urls(urls);
    const bool tls = !list.empty() && list.front().rfind("tls://", 0) == 0;
    for (const std::string& u : list)
        if ((u.rfind("tls://", 0) == 0) != tls || (!tls && !is_loopback_host(url_host(u))))
            return false;
    return true;
}

struct NatsConnection::Impl {
    NatsOptions options;
    natsOptions* opts = nullptr;
    natsConnection* conn = nullptr;
    std::vector<natsSubscription*> subs;
    std::mutex mutex;
    std::condition_variable ready;
    std::deque<BrokerMessage> queue;
    std::atomic<std::uint64_t> errors{0};

    // On libnats's delivery thread: copy and queue (the message is ours to destroy).
    static void on_message(natsConnection*, natsSubscription*, natsMsg* msg, void* closure) {
        auto* im = static_cast<Impl*>(closure);
        BrokerMessage m{natsMsg_GetSubject(msg),
                        std::string(natsMsg_GetData(msg),
                                    static_cast<std::size_t>(natsMsg_GetDataLength(msg)))};
        natsMsg_Destroy(msg);
        {
            std::lock_guard<std::mutex> lock(im->mutex);
            im->queue.push_back(std::move(m));
        }
        im->ready.notify_one();
    }

    static void on_error(natsConnection* nc, natsSubscription*, natsStatus s, void* closure) {
        auto* im = static_cast<Impl*>(closure);
        const char* text = nullptr;
        if (natsConnection_GetLastError(nc, &text) == NATS_OK || text == nullptr)
            text = natsStatus_GetText(s);
        // The first, then one in a hundred: a misconfigured permission repeats every step.
        if (im->errors.fetch_add(1) % 100 == 0)
            std::fprintf(stderr, "NATS at %s: %s (%llu such errors)\n", im->options.url.c_str(),
                         text, static_cast<unsigned long long>(im->errors.load()));
    }

    void check(natsStatus s, const char* what) const {
        if (s != NATS_OK)
            throw BrokerError(fmt::format("NATS {} at {}: {}", what, options.url, nats_text(s)));
    }

    ~Impl() {
        for (natsSubscription* s : subs) natsSubscription_Destroy(s);
        if (conn != nullptr) {
            natsConnection_Close(conn);
            natsConnection_Destroy(conn);
        }
        if (opts != nullptr) natsOptions_Destroy(opts);
    }
};

NatsConnection::NatsConnection(const NatsOptions& options) : impl_(std::make_unique<Impl>()) {
    Impl& im = *impl_;
    im.options = core::require_valid(options, "nats");
    const std::vector<std::string> urls = split_urls(options.url);
    std::vector<const char*> servers;
    for (const auto& u : urls) servers.push_back(u.c_str());
    im.check(natsOptions_Create(&im.opts), "options");
    im.check(natsOptions_SetServers(im.opts, servers.data(), static_cast<int>(servers.size())),
             "server list");
    im.check(natsOptions_SetName(im.opts, options.name.c_str()), "name");
    im.check(natsOptions_SetTimeout(im.opts, to_ms(options.connect_timeout_s)), "timeout");
    im.check(natsOptions_SetMaxReconnect(im.opts, options.max_reconnects), "reconnects");
    im.check(natsOptions_SetReconnectWait(im.opts, to_ms(options.reconnect_wait_s)),
             "reconnect wait");
    // The servers in the order given: the first is the one a test or an operator expects.
    im.check(natsOptions_SetNoRandomize(im.opts, true), "server order");
    if (!options.user.empty())
        im.check(natsOptions_SetUserInfo(im.opts, options.user.c_str(), options.password.c_str()),
                 "credential");
    if (options.url.rfind("tls://", 0) == 0) {
        im.check(natsOptions_SetSecure(im.opts, true), "TLS");
        im.check(natsOptions_SetExpectedHostname(im.opts, url_host(urls.front()).c_str()),
                 "TLS host name");
        if (!options.tls_ca_file.empty())
            im.check(natsOptions_LoadCATrustedCertificates(im.opts, options.tls_ca_file.c_str()),
                     "TLS CA file");
    }
    // A publish or subscription the broker's permissions refuse comes back asynchronously;
    // it is a deployment error (or a forger with a stolen identity), so it is said.
    im.check(natsOptions_SetErrorHandler(im.opts, &Impl::on_error, impl_.get()), "error handler");
    const natsStatus s = natsConnection_Connect(&im.conn, im.opts);
    if (s != NATS_OK) {
        im.conn = nullptr;
        throw BrokerError(
            fmt::format("cannot connect to the NATS server at {}: {}", options.url, nats_text(s)));
    }
}

NatsConnection::~NatsConnection() = default;

void NatsConnection::publish(std::string_view subject, std::string_view payload) {
    const std::string subj(subject);
    impl_->check(natsConnection_Publish(impl_->conn, subj.c_str(), payload.data(),
                                        static_cast<int>(payload.size())),
                 "publish");
}

void NatsConnection::subscribe(std::string_view subject) {
    natsSubscription* sub = nullptr;
    const std::string subj(subject);
    impl_->check(
        natsConnection_Subscribe(&sub, impl_->conn, subj.c_str(), &Impl::on_message, impl_.get()),
        "subscribe");
    impl_->subs.push_back(sub);
}

bool NatsConnection::wait(BrokerMessage* out, double timeout_s) {
    Impl& im = *impl_;
    std::unique_lock<std::mutex> lock(im.mutex);
    if (!im.ready.wait_for(lock, std::chrono::duration<double>(timeout_s),
                           [&] { return !im.queue.empty(); }))
        return false;
    *out = std::move(im.queue.front());
    im.queue.pop_front();
    return true;
}

void NatsConnection::flush(double timeout_s) {
    impl_->check(natsConnection_FlushTimeout(impl_->conn, to_ms(timeout_s)), "flush");
}

bool NatsConnection::connected() const {
    return natsConnection_Status(impl_->conn) == NATS_CONN_STATUS_CONNECTED;
}

BrokerCounters NatsConnection::counters() const {
    BrokerCounters c;
    natsStatistics* stats = nullptr;
    if (natsStatistics_Create(&stats) != NATS_OK) return c;
    if (natsConnection_GetStats(impl_->conn, stats) == NATS_OK) {
        std::uint64_t in = 0, in_bytes = 0, out = 0, out_bytes = 0, reconnects = 0;
        natsStatistics_GetCounts(stats, &in, &in_bytes, &out, &out_bytes, &reconnects);
        c = {in, out, in_bytes, out_bytes, reconnects};
    }
    natsStatistics_Destroy(stats);
    return c;
}

const std::string& NatsConnection::url() const {
    return impl_->options.url;
}

}  // namespace packetgrid::net
