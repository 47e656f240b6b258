// GET /device answered on the I/O thread (Api::answer_at_once): only with a token the store
// knows from memory and a body that is current (nothing it shows changed since it was built,
// and it is young), byte for byte the body a worker would have sent; anything else takes its
// lane.
#include <gtest/gtest.h>

#include <chrono>
#include <optional>
#include <string>
#include <thread>

#include "api_fixture.hpp"
#include "device_body.hpp"

namespace {

using ankle::daemon::HttpRequest;
using ankle::daemon::HttpResponse;
using ankle::daemon::test_support::ApiRoutes;
using ankle::daemon::test_support::request;

TEST_F(ApiRoutes, GetDeviceIsAnsweredAtOnceFromTheBodyAWorkerBuilt) {
  const HttpRequest get = request("GET", "/api/v1/device", observer_);
  int answered = 0;
  for (int i = 0; i < 50; ++i) {
    const HttpResponse built = api_->handle(get);  // a worker's answer: builds the body
    ASSERT_EQ(built.status, 200u) << built.body;
    const std::optional<HttpResponse> fast = api_->answer_at_once(get);
    if (!fast) continue;  // the hub drained the loop in between: the body is no longer current
    ++answered;
    EXPECT_EQ(fast->status, 200u);
    EXPECT_EQ(fast->content_type, built.content_type);
    EXPECT_EQ(fast->body, built.body);  // nothing else built one since
  }
  // The hub changes what the body shows at most 100 times a second (and on each event).
  EXPECT_GT(answered, 25);
}

TEST_F(ApiRoutes, WhatTheIoThreadCannotAnswerTakesItsLane) {
  ASSERT_EQ(api_->handle(request("GET", "/api/v1/device", observer_)).status, 200u);
  // No token, a wrong one, another route or method, another spelling: the worker answers (401,
  // 404, 405) as it always did.
  for (const HttpRequest& r :
       {request("GET", "/api/v1/device"), request("GET", "/api/v1/device", "not-a-token"),
        request("POST", "/api/v1/device", observer_),
        request("GET", "/api/v1/device/limits", observer_),
        request("GET", "/api/v1/device/", observer_), request("GET", "/device", observer_),
        request("GET", "/api/v1/device", observer_, "{}")}) {
    EXPECT_FALSE(api_->answer_at_once(r)) << r.method << " " << r.path;
  }
  // A body older than two hub periods is never served, even if the hub has stopped.
  const ankle::daemon::routes::DeviceBodyCache cache(*device_);
  ASSERT_TRUE(cache.build());
  std::this_thread::sleep_for(std::chrono::milliseconds(40));
  EXPECT_FALSE(cache.current(0.02));
}

}  // namespace
