// SPDX-License-Identifier: MIT
#include "packetgrid/net/mqtt_client.hpp"

#include <fmt/format.h>
#include <mosquitto.h>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>

namespace packetgrid::net {

std::string mqtt_url(const MqttOptions& o) {
    return fmt::format("mqtt://{}:{}", o.host, o.port);
}

namespace {
std::once_flag g_lib_init;
}  // namespace

struct MqttClient::Impl {
    MqttOptions options;
    mosquitto* m = nullptr;
    std::mutex mutex;
    std::condition_variable changed;
    bool connected = false, lost = false;
    int connect_rc = -1;
    int acked_mid = -1;
    bool acked_refused = false;  // SUBACK 0x80: the broker refused the subscription
    std::deque<std::pair<std::string, std::string>> inbox;  // topic, payload

    [[noreturn]] void fail(const std::string& what) const {
        throw core::IoError(fmt::format("{}: {}", mqtt_url(options), what));
    }
    template <class Pred>
    bool wait(Pred pred) {
        std::unique_lock lock(mutex);
        return changed.wait_for(lock, std::chrono::duration<double>(options.timeout_s), pred);
    }

    static void on_connect(mosquitto*, void* self, int rc) {
        auto* im = static_cast<Impl*>(self);
        std::lock_guard lock(im->mutex);
        im->connect_rc = rc;
        im->connected = rc == 0;
        im->changed.notify_all();
    }
    static void on_disconnect(mosquitto*, void* self, int) {
        auto* im = static_cast<Impl*>(self);
        std::lock_guard lock(im->mutex);
        im->connected = false;
        im->lost = true;
        im->changed.notify_all();
    }
    static void on_subscribe(mosquitto*, void* self, int mid, int n, const int* granted) {
        auto* im = static_cast<Impl*>(self);
        std::lock_guard lock(im->mutex);
        im->acked_mid = mid;
        im->acked_refused = n < 1 || granted[0] == 0x80;
        im->changed.notify_all();
    }
    static void on_message(mosquitto*, void* self, const mosquitto_message* msg) {
        auto* im = static_cast<Impl*>(self);
        std::lock_guard lock(im->mutex);
        im->inbox.emplace_back(std::string(msg->topic),
                               std::string(static_cast<const char*>(msg->payload),
                                           static_cast<std::size_t>(msg->payloadlen)));
        im->changed.notify_all();
    }
};

MqttClient::MqttClient(const MqttOptions& options) : impl_(std::make_unique<Impl>()) {
    std::call_once(g_lib_init, [] { mosquitto_lib_init(); });
    Impl& im = *impl_;
    im.options = options;
    im.m = mosquitto_new(options.client_id.c_str(), /*clean_session=*/true, &im);
    if (im.m == nullptr) im.fail("cannot make an MQTT client");
    if (!options.username.empty() &&
        mosquitto_username_pw_set(im.m, options.username.c_str(), options.password.c_str()) !=
            MOSQ_ERR_SUCCESS)
        im.fail("cannot set the MQTT credential");
    mosquitto_connect_callback_set(im.m, &Impl::on_connect);
    mosquitto_disconnect_callback_set(im.m, &Impl::on_disconnect);
    mosquitto_subscribe_callback_set(im.m, &Impl::on_subscribe);
    mosquitto_message_callback_set(im.m, &Impl::on_message);
    const int rc = mosquitto_connect_async(im.m, options.host.c_str(), options.port, 60);
    if (rc != MOSQ_ERR_SUCCESS) {
        mosquitto_destroy(im.m);
        im.m = nullptr;
        im.fail(fmt::format("cannot connect ({})", mosquitto_strerror(rc)));
    }
    mosquitto_loop_start(im.m);
    if (!im.wait([&] { return im.connect_rc >= 0 || im.lost; }) || !im.connected) {
        const int why = im.connect_rc;
        mosquitto_disconnect(im.m);
        mosquitto_loop_stop(im.m, true);
        mosquitto_destroy(im.m);
        im.m = nullptr;
        im.fail(why > 0 ? fmt::format("connection refused ({})", mosquitto_connack_string(why))
                        : std::string("no answer within the timeout"));
    }
}

MqttClient::~MqttClient() {
    if (impl_->m == nullptr) return;
    mosquitto_disconnect(impl_->m);
    mosquitto_loop_stop(impl_->m, true);
    mosquitto_destroy(impl_->m);
}

void MqttClient::subscribe(const std::string& topic) {
    Impl& im = *impl_;
    int mid = 0;
    const int rc = mosquitto_subscribe(im.m, &mid, topic.c_str(), 0);
    if (rc != MOSQ_ERR_SUCCESS)
        im.fail(fmt::format("cannot subscribe to {} ({})", topic, mosquitto_strerror(rc)));
    if (!im.wait([&] { return im.acked_mid == mid || im.lost; }) || im.lost)
        im.fail(fmt::format("no acknowledgement of the subscription to {}", topic));
    if (im.acked_refused) im.fail(fmt::format("the broker refused the subscription to {}", topic));
}

void MqttClient::publish(const std::string& topic, std::string_view payload) {
    Impl& im = *impl_;
    const int rc = mosquitto_publish(im.m, nullptr, topic.c_str(), static_cast<int>(payload.size()),
                                     payload.data(), 0, false);
    if (rc != MOSQ_ERR_SUCCESS)
        im.fail(fmt::format("cannot publish to {} ({})", topic, mosquitto_strerror(rc)));
}

std::optional<std::string> MqttClient::receive(double timeout_s, std::string* topic) {
    Impl& im = *impl_;
    std::unique_lock lock(im.mutex);
    im.changed.wait_for(lock, std::chrono::duration<double>(timeout_s),
                        [&] { return !im.inbox.empty() || im.lost; });
    if (im.inbox.empty()) return std::nullopt;
    auto [from, out] = std::move(im.inbox.front());
    im.inbox.pop_front();
    if (topic) *topic = std::move(from);
    return std::move(out);
}

}  // namespace packetgrid::net
