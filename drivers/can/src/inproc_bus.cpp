#include "inproc_bus.hpp"

#include <algorithm>
#include <map>

namespace ankle::can {
namespace {

class InprocTransport final : public Transport {
 public:
  InprocTransport(std::shared_ptr<InprocBus> bus, std::shared_ptr<InprocBus::Queue> queue,
                  std::string uri)
      : bus_(std::move(bus)), queue_(std::move(queue)), uri_(std::move(uri)) {}
  ~InprocTransport() override { bus_->detach(queue_.get()); }

  std::error_code send(const Frame& frame) noexcept override {
    if (frame.dlc > 8) return TransportError::invalid_frame;
    return bus_->broadcast(queue_.get(), frame);
  }

  std::error_code receive(Frame& frame, std::chrono::microseconds timeout) noexcept override {
    std::unique_lock lock(queue_->mutex);
    if (queue_->size == 0) {
      // A poll (timeout 0) must not enter the condition variable: libstdc++ makes a futex
      // system call even for a deadline already past, once per empty poll of every cycle.
      if (timeout <= std::chrono::microseconds::zero()) return TransportError::timeout;
      if (!queue_->ready.wait_for(lock, timeout, [this] { return queue_->size > 0; }))
        return TransportError::timeout;
    }
    frame = queue_->ring[queue_->head];
    queue_->head = (queue_->head + 1) % queue_->ring.size();
    --queue_->size;
    return {};
  }

  const std::string& uri() const noexcept override { return uri_; }

 private:
  std::shared_ptr<InprocBus> bus_;
  std::shared_ptr<InprocBus::Queue> queue_;
  std::string uri_;
};

}  // namespace

std::shared_ptr<InprocBus> InprocBus::named(std::string_view name) {
  static std::mutex registry_mutex;
  static std::map<std::string, std::weak_ptr<InprocBus>, std::less<>> registry;
  const std::lock_guard lock(registry_mutex);
  auto it = registry.find(name);
  if (it != registry.end()) {
    if (auto bus = it->second.lock()) return bus;
  }
  auto bus = std::make_shared<InprocBus>();
  registry[std::string(name)] = bus;
  return bus;
}

std::unique_ptr<Transport> InprocBus::connect(std::string uri, std::size_t queue_capacity) {
  auto queue = std::make_shared<Queue>(queue_capacity);
  {
    const std::lock_guard lock(mutex_);
    queues_.push_back(queue);
  }
  return std::make_unique<InprocTransport>(shared_from_this(), std::move(queue), std::move(uri));
}

bool InprocBus::Queue::push(const Frame& f) noexcept {
  {
    const std::lock_guard lock(mutex);
    if (size == ring.size()) return false;
    ring[(head + size) % ring.size()] = f;
    ++size;
  }
  ready.notify_one();
  return true;
}

std::error_code InprocBus::broadcast(const Queue* from, const Frame& frame) noexcept {
  bool dropped = false;
  const std::lock_guard lock(mutex_);
  for (const auto& q : queues_) {
    if (q.get() != from) dropped = !q->push(frame) || dropped;
  }
  return dropped ? std::error_code(TransportError::queue_full) : std::error_code{};
}

void InprocBus::detach(const Queue* queue) noexcept {
  const std::lock_guard lock(mutex_);
  std::erase_if(queues_, [queue](const auto& q) { return q.get() == queue; });
}

}  // namespace ankle::can
