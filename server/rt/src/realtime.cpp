#include "ankle/rt/realtime.hpp"

#include <fcntl.h>
#include <link.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <string_view>

namespace ankle::rt {
namespace {
constexpr std::int64_t kNsPerS = 1'000'000'000;

void add_ns(timespec& t, std::int64_t ns) noexcept {
  t.tv_nsec += ns;
  while (t.tv_nsec >= kNsPerS) {
    t.tv_nsec -= kNsPerS;
    ++t.tv_sec;
  }
}
std::int64_t diff_ns(const timespec& a, const timespec& b) noexcept {
  return (a.tv_sec - b.tv_sec) * kNsPerS + (a.tv_nsec - b.tv_nsec);
}
// The objects the loop's code runs in: the program itself and the C and C++ runtimes. Nothing
// else is called from the loop (docs/architecture.md: the loop links core, safety, control,
// drivers and rt, and those only the runtimes).
bool runs_the_loop(std::string_view path) noexcept {
  if (path.empty()) return true;  // the main program
  const std::string_view base = path.substr(path.find_last_of('/') + 1);
  for (const std::string_view lib :
       {"libc.so", "libm.so", "libstdc++.so", "libgcc_s.so", "ld-linux", "linux-vdso"})
    if (base.substr(0, lib.size()) == lib) return true;
  return false;
}

struct LockWalk {
  LoopMemory* report;
};

int lock_object(dl_phdr_info* info, std::size_t /*size*/, void* data) {
  auto& walk = *static_cast<LockWalk*>(data);
  if (!runs_the_loop(info->dlpi_name != nullptr ? info->dlpi_name : "")) return 0;
  const auto page = static_cast<std::uintptr_t>(sysconf(_SC_PAGESIZE));
  bool any = false;
  for (int i = 0; i < info->dlpi_phnum; ++i) {
    const ElfW(Phdr)& ph = info->dlpi_phdr[i];
    if (ph.p_type != PT_LOAD || ph.p_memsz == 0) continue;
    const std::uintptr_t begin = (info->dlpi_addr + ph.p_vaddr) & ~(page - 1);
    const std::uintptr_t end = info->dlpi_addr + ph.p_vaddr + ph.p_memsz;
    // mlock faults the range in (writable private pages copied now, not on the loop's first
    // write) and keeps it. The address comes from the ELF headers as an integer.
    // NOLINTNEXTLINE(performance-no-int-to-ptr)
    if (mlock(reinterpret_cast<void*>(begin), end - begin) != 0) {
      if (walk.report->error.empty())
        walk.report->error = std::string("mlock of ") +
                             (info->dlpi_name[0] != '\0' ? info->dlpi_name : "the program") +
                             " failed: " + std::strerror(errno);
      continue;
    }
    walk.report->code_bytes += end - begin;
    any = true;
  }
  if (any) ++walk.report->objects;
  return 0;
}
// Every private writable mapping that exists now (the heap, the loop's rings and buffers, the
// libraries' data), faulted in: what the loop allocated before its first cycle is resident
// whether or not it was written yet. What other threads map later is locked as they touch it.
void lock_writable_mappings(LoopMemory& r) {
  std::FILE* maps = std::fopen("/proc/self/maps", "re");
  if (maps == nullptr) {
    if (r.error.empty()) r.error = std::string("/proc/self/maps: ") + std::strerror(errno);
    return;
  }
  char line[512];
  while (std::fgets(line, sizeof line, maps) != nullptr) {
    unsigned long begin = 0, end = 0;
    char perms[5] = {};
    if (std::sscanf(line, "%lx-%lx %4s", &begin, &end, perms) != 3) continue;
    if (perms[1] != 'w' || perms[3] != 'p') continue;
    // The address comes from /proc as an integer.
    // NOLINTNEXTLINE(performance-no-int-to-ptr)
    if (mlock(reinterpret_cast<void*>(begin), end - begin) == 0) {
      r.data_bytes += end - begin;
    } else if (r.error.empty()) {
      r.error = std::string("mlock of ") + line + " failed: " + std::strerror(errno);
    }
  }
  (void)std::fclose(maps);
}
}  // namespace

LoopMemory lock_loop_memory() noexcept {
  LoopMemory r;
  try {
    // MCL_ONFAULT: a page is locked once touched, not faulted in at once. Locking every page of
    // every library (Fast DDS, OpenSSL, SQLite) cost 27 MB of RAM that the loop never reads;
    // what the loop does read is faulted in and locked explicitly below.
    if (mlockall(MCL_CURRENT | MCL_FUTURE | MCL_ONFAULT) != 0) {
      r.error = std::string("mlockall failed: ") + std::strerror(errno);
      return r;
    }
    LockWalk walk{&r};
    (void)dl_iterate_phdr(lock_object, &walk);
    lock_writable_mappings(r);
    // The calling thread's whole stack, so that a deep call the loop makes rarely (an
    // e-stop's) does not fault.
    pthread_attr_t attr;
    if (pthread_getattr_np(pthread_self(), &attr) == 0) {
      void* stack = nullptr;
      std::size_t stack_size = 0;
      if (pthread_attr_getstack(&attr, &stack, &stack_size) == 0 && mlock(stack, stack_size) == 0)
        r.stack_bytes = stack_size;
      else if (r.error.empty())
        r.error = std::string("the loop's stack not locked: ") + std::strerror(errno);
      pthread_attr_destroy(&attr);
    }
    r.locked = r.error.empty();
  } catch (...) {  // out of memory while writing the error: the flag still tells
    r.locked = false;
  }
  return r;
}

std::string pin_thread_to_cpu(int cpu) {
  if (cpu < 0 || cpu >= CPU_SETSIZE) return "no such CPU: " + std::to_string(cpu);
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  const int rc = pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
  if (rc != 0) return "CPU " + std::to_string(cpu) + " not set: " + std::strerror(rc);
  return {};
}

std::string set_default_thread_stack(std::size_t bytes) {
  pthread_attr_t attr;
  if (const int rc = pthread_attr_init(&attr); rc != 0)
    return std::string("thread attributes: ") + std::strerror(rc);
  int rc = pthread_attr_setstacksize(&attr, bytes);
  if (rc == 0) rc = pthread_setattr_default_np(&attr);
  pthread_attr_destroy(&attr);
  if (rc != 0) return std::string("default thread stack not set: ") + std::strerror(rc);
  return {};
}

RealtimeReport configure_realtime_thread(int priority, bool lock_memory, int cpu) {
  RealtimeReport r;
  if (cpu >= 0) {
    r.affinity_error = pin_thread_to_cpu(cpu);
    if (r.affinity_error.empty()) r.cpu = cpu;
  }
  r.priority =
      std::clamp(priority, sched_get_priority_min(SCHED_FIFO), sched_get_priority_max(SCHED_FIFO));
  sched_param param{};
  param.sched_priority = r.priority;
  const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
  r.sched_fifo = rc == 0;
  if (rc != 0) r.sched_error = std::string("SCHED_FIFO not set: ") + std::strerror(rc);
  if (lock_memory) {
    const LoopMemory m = lock_loop_memory();
    r.memory_locked = m.locked;
    r.lock_error = m.error;
  }
  return r;
}

CpuWakeupLatency::CpuWakeupLatency(int max_us) noexcept {
  fd_ = ::open("/dev/cpu_dma_latency", O_WRONLY | O_CLOEXEC);
  if (fd_ < 0) {
    error_ = std::string("/dev/cpu_dma_latency: ") + std::strerror(errno);
    return;
  }
  const std::int32_t value = std::max(0, max_us);
  if (::write(fd_, &value, sizeof(value)) != static_cast<ssize_t>(sizeof(value))) {
    error_ = std::string("/dev/cpu_dma_latency: ") + std::strerror(errno);
    ::close(fd_);
    fd_ = -1;
  }
}

CpuWakeupLatency::~CpuWakeupLatency() {
  if (fd_ >= 0) ::close(fd_);  // the kernel drops the request with the descriptor
}

void PeriodicTimer::start() noexcept {
  clock_gettime(CLOCK_MONOTONIC, &next_);
}

PeriodicTimer::Tick PeriodicTimer::wait() noexcept {
  add_ns(next_, period_ns_);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next_, nullptr) == EINTR) {
  }
  timespec now{};
  clock_gettime(CLOCK_MONOTONIC, &now);
  Tick tick;
  tick.deadline_ns = to_ns(next_);
  tick.lateness_ns = std::max<std::int64_t>(0, diff_ns(now, next_));
  if (tick.lateness_ns >= period_ns_) {
    // Missed whole periods: skip them rather than firing a burst of catch-up cycles.
    tick.overrun = true;
    const std::int64_t missed = tick.lateness_ns / period_ns_;
    add_ns(next_, missed * period_ns_);
  }
  return tick;
}

void JitterStats::add(std::int64_t lateness_ns, bool overrun) noexcept {
  // Single writer: plain load + store, no read-modify-write needed.
  const auto bin = static_cast<std::size_t>(std::clamp<std::int64_t>(lateness_ns / 1000, 0, kBins));
  constexpr auto relaxed = std::memory_order_relaxed;
  bins_[bin].store(bins_[bin].load(relaxed) + 1, relaxed);
  if (overrun) overruns_.store(overruns_.load(relaxed) + 1, relaxed);
  if (lateness_ns > worst_ns_.load(relaxed)) worst_ns_.store(lateness_ns, relaxed);
  count_.store(count_.load(relaxed) + 1, std::memory_order_release);
}

double JitterStats::percentile_us(double p) const noexcept {
  const std::uint64_t count = count_.load(std::memory_order_acquire);
  if (count == 0) return 0.0;
  const auto rank =
      static_cast<std::uint64_t>(std::ceil(std::clamp(p, 0.0, 1.0) * static_cast<double>(count)));
  std::uint64_t seen = 0;
  for (std::size_t b = 0; b <= kBins; ++b) {
    seen += bins_[b].load(std::memory_order_relaxed);
    if (seen >= std::max<std::uint64_t>(rank, 1))
      return static_cast<double>(b + 1);  // upper edge of the bin
  }
  return static_cast<double>(kBins);
}

}  // namespace ankle::rt
