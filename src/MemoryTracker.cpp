#include "MemoryTracker.hpp"

#include <Kokkos_Core.hpp>
#include <atomic>

namespace bagnold::memory {
namespace {

std::atomic<std::int64_t> held{0};
std::atomic<std::int64_t> peak{0};
bool installed = false;

void on_allocate(const Kokkos_Profiling_SpaceHandle, const char*, const void*, const std::uint64_t size) {
  const std::int64_t now = held += static_cast<std::int64_t>(size);
  std::int64_t seen = peak.load();
  while (now > seen && !peak.compare_exchange_weak(seen, now)) {
  }
}

void on_deallocate(const Kokkos_Profiling_SpaceHandle, const char*, const void*, const std::uint64_t size) {
  held -= static_cast<std::int64_t>(size);
}

}  // namespace

void start_tracking() {
  if (installed) return;
  Kokkos::Tools::Experimental::set_allocate_data_callback(on_allocate);
  Kokkos::Tools::Experimental::set_deallocate_data_callback(on_deallocate);
  installed = true;
}

bool tracking() { return installed; }
std::int64_t current_bytes() { return held.load(); }
std::int64_t peak_bytes() { return peak.load(); }
void reset_peak() { peak = held.load(); }

}  // namespace bagnold::memory
