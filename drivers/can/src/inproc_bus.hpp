// In-process CAN bus: every endpoint receives every frame sent by the others, as on a real
// bus. Receive queues are fixed-capacity rings allocated at connect; sending allocates
// nothing. Used by tests and by the simulator embedded in the daemon.
#pragma once

#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "ankle/can/transport.hpp"

namespace ankle::can {

class InprocBus : public std::enable_shared_from_this<InprocBus> {
 public:
  /// The bus of that name, created on first use; it lives while an endpoint holds it.
  static std::shared_ptr<InprocBus> named(std::string_view name);

  std::unique_ptr<Transport> connect(std::string uri, std::size_t queue_capacity = 4096);

  struct Queue {
    explicit Queue(std::size_t capacity) : ring(capacity) {}
    std::mutex mutex;
    std::condition_variable ready;
    std::vector<Frame> ring;
    std::size_t head = 0, size = 0;
    bool push(const Frame& f) noexcept;  // false when full
  };

  std::error_code broadcast(const Queue* from, const Frame& frame) noexcept;
  void detach(const Queue* queue) noexcept;

 private:
  std::mutex mutex_;
  std::vector<std::shared_ptr<Queue>> queues_;
};

}  // namespace ankle::can
