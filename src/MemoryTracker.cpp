#include "MemoryTracker.hpp"

#include <Kokkos_Core.hpp>
#include <atomic>
#include <cstring>

namespace bagnold::memory {
namespace {

std::atomic<std::int64_t> held{0};
std::atomic<std::int64_t> peak{0};
bool installed = false;
bool in_step = false;
std::int64_t copies = 0;
std::int64_t copy_bytes = 0;

void on_allocate(const Kokkos_Profiling_SpaceHandle, const char*, const void*, const std::uint64_t size) {
  const std::int64_t now = held += static_cast<std::int64_t>(size);
  std::int64_t seen = peak.load();
  while (now > seen && !peak.compare_exchange_weak(seen, now)) {
  }
}

void on_deallocate(const Kokkos_Profiling_SpaceHandle, const char*, const void*, const std::uint64_t size) {
  held -= static_cast<std::int64_t>(size);
}

bool host_memory(const Kokkos_Profiling_SpaceHandle& space) {
  return std::strcmp(space.name, "Host") == 0 || std::strcmp(space.name, "CudaHostPinned") == 0;
}

void on_deep_copy(Kokkos_Profiling_SpaceHandle dst, const char*, const void*, Kokkos_Profiling_SpaceHandle src,
                  const char* src_name, const void*, std::uint64_t size) {
  if (!in_step || host_memory(dst) == host_memory(src)) return;
  if (src_name && std::strcmp(src_name, "Scalar") == 0) return;  // a fill: one value, no array
  ++copies;
  copy_bytes += static_cast<std::int64_t>(size);
}

}  // namespace

void start_tracking() {
  if (installed) return;
  Kokkos::Tools::Experimental::set_allocate_data_callback(on_allocate);
  Kokkos::Tools::Experimental::set_deallocate_data_callback(on_deallocate);
  Kokkos::Tools::Experimental::set_begin_deep_copy_callback(on_deep_copy);
  installed = true;
}

bool tracking() { return installed; }
std::int64_t current_bytes() { return held.load(); }
std::int64_t peak_bytes() { return peak.load(); }
void reset_peak() { peak = held.load(); }
void begin_step() { in_step = true; }
void end_step() { in_step = false; }
std::int64_t step_copies() { return copies; }
std::int64_t step_copy_bytes() { return copy_bytes; }

}  // namespace bagnold::memory
