// The REST API in-process, without HTTP (tests/daemon): the simulated device, a store in a
// temporary directory, the Api over them and a token per role.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "ankle/api/api.hpp"
#include "ankle/service/device_service.hpp"
#include "ankle/store/store.hpp"

namespace ankle::daemon::test_support {

using nlohmann::json;

inline const json kShortPlan = {{"profile", "blended"}, {"motion", "plantarflexion_dorsiflexion"},
                                {"amplitude_deg", 5.0}, {"omega_max_deg_s", 10.0},
                                {"ramp_s", 0.3},        {"cycles", 1}};

inline HttpRequest request(std::string method, std::string path, std::string token = {},
                           std::string body = {}) {
  HttpRequest r;
  r.method = std::move(method);
  r.path = std::move(path);
  if (!token.empty()) r.authorization = "Bearer " + token;
  r.body = std::move(body);
  r.host = "127.0.0.1:8080";
  r.remote = "127.0.0.1";
  return r;
}

/// The simulated device, a temporary store, the API over them and a token per role.
class ApiRoutes : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/ankle-api-routes-XXXXXX";
    ASSERT_NE(mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
    std::filesystem::create_directories(dir_ / "web");
    store_ = std::make_unique<ankle::store::Store>((dir_ / "ankled.db").string());
    using ankle::store::Role;
    observer_ =
        store_->issue_token(store_->add_user("observer", Role::observer, "observer-pass"), 3600.0)
            .token;
    therapist_ =
        store_
            ->issue_token(store_->add_user("therapist", Role::therapist, "therapist-pass"), 3600.0)
            .token;
    admin_ =
        store_->issue_token(store_->add_user("admin", Role::admin, "admin-pass-1"), 3600.0).token;
    ankle::control::LoopOptions lo;
    lo.try_sched_fifo = false;
    lo.lock_memory = false;
    device_ =
        std::make_unique<ankle::daemon::DeviceService>(ankle::daemon::DeviceOptions{}, lo, *store_);
    ankle::daemon::ApiOptions ao;
    ao.web_dir = (dir_ / "web").string();
    api_ = std::make_unique<ankle::daemon::Api>(*device_, *store_, ao);
  }
  void TearDown() override {
    api_.reset();
    device_.reset();
    store_.reset();
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }

  HttpResponse call(const std::string& method, const std::string& path, const std::string& token,
                    const json& body = nullptr) {
    return api_->handle(
        request(method, "/api/v1" + path, token, body.is_null() ? "" : body.dump()));
  }
  static json body_of(const HttpResponse& r) { return json::parse(r.body); }
  /// The error document of `r`, after checking its status.
  static json error_of(const HttpResponse& r, unsigned status) {
    EXPECT_EQ(r.status, status) << r.body;
    const json b = json::parse(r.body);
    EXPECT_TRUE(b.contains("error")) << r.body;
    return b.value("error", json::object());
  }
  std::int64_t add_patient() {
    const HttpResponse r = call("POST", "/patients", therapist_, {{"pseudonym", "P-1"}});
    EXPECT_EQ(r.status, 201u) << r.body;
    return body_of(r)["id"].get<std::int64_t>();
  }
  std::string state() {
    return body_of(call("GET", "/device", observer_)).value("state", std::string());
  }
  bool wait_state(const std::string& want, double timeout_s) {
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < deadline) {
      if (state() == want) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }

  std::filesystem::path dir_;
  std::unique_ptr<ankle::store::Store> store_;
  std::unique_ptr<ankle::daemon::DeviceService> device_;
  std::unique_ptr<ankle::daemon::Api> api_;
  std::string observer_, therapist_, admin_;
};

}  // namespace ankle::daemon::test_support
