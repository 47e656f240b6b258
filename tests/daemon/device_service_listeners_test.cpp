// DeviceService's listeners given at construction (ankle/service/device_service.hpp): they see
// every notification from the first, so that what the store keeps — the boot's restart safety
// event among it — also reaches DDS; and its clinic records, whose outbox rows the store keeps
// in the records' own transactions from the first record on. Subscribed after the constructor,
// the DDS publisher once missed that event on a robot restarted mid-backfill (clinic.outbox:
// three events in the robot's store, two in its outbox and in PostgreSQL).
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <memory>
#include <optional>
#include <thread>
#include <variant>
#include <vector>

#include "ankle/service/device_service.hpp"
#include "ankle/store/store.hpp"

namespace ankle::daemon {
namespace {

/// A store in a temporary directory and the loop's options for a test (no SCHED_FIFO).
class DeviceServiceListeners : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/ankle-service-listeners-XXXXXX";
    ASSERT_NE(mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
    store_ = std::make_unique<store::Store>((dir_ / "ankled.db").string());
    loop_.try_sched_fifo = false;
    loop_.lock_memory = false;
  }
  void TearDown() override {
    store_.reset();
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  /// Waits until the store holds the boot's events (the latched `restart`): how many.
  std::size_t boot_events() {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (store_->safety_events(std::nullopt).empty() &&
           std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    return store_->safety_events(std::nullopt).size();
  }
  /// A listener counting the safety notifications into `heard`.
  static DeviceService::Listener counter(std::atomic<int>& heard) {
    return [&heard](const session::Notification& n) {
      if (std::holds_alternative<session::SafetyNotice>(n)) ++heard;
    };
  }

  std::filesystem::path dir_;
  std::unique_ptr<store::Store> store_;
  control::LoopOptions loop_;
};

TEST_F(DeviceServiceListeners, AListenerGivenAtConstructionSeesEverySafetyEventTheStoreKeeps) {
  std::atomic<int> heard{0};
  std::vector<DeviceService::Listener> listeners;
  listeners.push_back(counter(heard));
  const DeviceService device(DeviceOptions{}, loop_, *store_, std::move(listeners));
  const std::size_t kept = boot_events();
  ASSERT_GT(kept, 0U) << "the boot's restart event was never stored";
  EXPECT_EQ(store_->safety_events(std::nullopt).back().kind, "restart")
      << "newest first: the oldest is the boot's";
  // The hub stores, then notifies: give it a moment to hand the last one on.
  for (int i = 0; i < 100 && heard.load() < static_cast<int>(kept); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_EQ(heard.load(), static_cast<int>(store_->safety_events(std::nullopt).size()));
}

// Why the constructor takes them: subscribe() after the boot hears nothing of what went before,
// which is how the DDS publisher was subscribed (serve_command.cpp) when it missed the event.
TEST_F(DeviceServiceListeners, ASubscriberAfterTheBootMissesItsRestartEvent) {
  DeviceService device(DeviceOptions{}, loop_, *store_);
  ASSERT_GT(boot_events(), 0U);
  std::atomic<int> heard{0};
  (void)device.subscribe(counter(heard));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(heard.load(), 0) << "nothing new happened: nothing heard";
}

// The clinic's outbox (docs/clinic.md): each safety event the store keeps has its outbox row,
// written with it (the boot's restart event too), and a notification that is no record has
// none.
TEST_F(DeviceServiceListeners, EachRecordTheStoreKeepsHasItsOutboxRowFromTheFirst) {
  std::atomic<int> asked{0};
  const DeviceService::ClinicRecords records =
      [&asked](const session::Notification& n) -> std::optional<store::OutboxRecord> {
    ++asked;
    if (!std::holds_alternative<session::SafetyNotice>(n)) return std::nullopt;
    return store::OutboxRecord{"ankle_rehab_SafetyEvent",
                               std::get<session::SafetyNotice>(n).event.kind};
  };
  const DeviceService device(DeviceOptions{}, loop_, *store_, {}, records);
  ASSERT_GT(boot_events(), 0U) << "the boot's restart event was never stored";
  // Read again until no event came in between (each event and its row are one transaction).
  std::size_t events = 0;
  std::vector<store::OutboxEntry> rows;
  for (int i = 0; i < 100; ++i) {
    events = store_->safety_events(std::nullopt).size();
    rows = store_->outbox_pending(0, 100);
    if (events == store_->safety_events(std::nullopt).size()) break;
  }
  ASSERT_EQ(rows.size(), events) << "every safety event its row, and nothing else";
  EXPECT_EQ(rows.front().sample, "restart");
  EXPECT_GE(asked.load(), static_cast<int>(events));
}

}  // namespace
}  // namespace ankle::daemon
