#include "engine/MemoryTracker.hpp"

#include <Kokkos_Core.hpp>
#include <algorithm>
#include <atomic>
#include <cstring>
#include <map>
#include <mutex>
#include <unordered_map>
#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace bagnold::memory {
namespace {

std::atomic<std::int64_t> held{0};
std::atomic<std::int64_t> peak{0};
bool installed = false;
bool in_step = false;
std::int64_t copies = 0;
std::int64_t copy_bytes = 0;

// What is held, by allocation, and its sum by label when the peak was last reached.
std::mutex labels_mutex;
std::unordered_map<const void*, std::pair<std::string, std::int64_t>> live;
std::map<std::string, std::int64_t> at_peak;

void record_peak_labels() {  // labels_mutex held
  at_peak.clear();
  for (const auto& entry : live) at_peak[entry.second.first] += entry.second.second;
}

// Large host arrays on transparent huge pages where the kernel leaves that to madvise (Debian's
// default). At the 4x4 benchmark's size the state spans about 180 MB: with 4 KiB pages its streams
// cross a page, and a TLB entry, every 4 KiB, and the hardware prefetchers stop at each crossing
// (perf/README.md measures the gain). The hook runs before the View's first touch, so the pages
// are faulted in huge; only the 2 MiB-aligned interior can be (memory glibc hands out again after
// a free is already faulted in and stays small). A refusal costs only speed. Pinned host memory
// (CudaHostPinned) is the CUDA driver's and is left alone.
void advise_huge_pages(const void* ptr, const std::uint64_t size) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  constexpr std::uintptr_t huge = std::uintptr_t(2) << 20;
  const auto start = reinterpret_cast<std::uintptr_t>(ptr);
  const std::uintptr_t first = (start + huge - 1) & ~(huge - 1), last = (start + size) & ~(huge - 1);
  if (last > first) madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
#else
  (void)ptr, (void)size;
#endif
}

void on_allocate(const Kokkos_Profiling_SpaceHandle space, const char* label, const void* ptr,
                 const std::uint64_t size) {
  if (std::strcmp(space.name, "Host") == 0) advise_huge_pages(ptr, size);
  std::lock_guard<std::mutex> lock(labels_mutex);
  live[ptr] = {label ? label : "", static_cast<std::int64_t>(size)};
  const std::int64_t now = held += static_cast<std::int64_t>(size);
  if (now > peak.load()) {
    peak = now;
    record_peak_labels();
  }
}

void on_deallocate(const Kokkos_Profiling_SpaceHandle, const char*, const void* ptr, const std::uint64_t size) {
  std::lock_guard<std::mutex> lock(labels_mutex);
  live.erase(ptr);
  held -= static_cast<std::int64_t>(size);
}

bool host_memory(const Kokkos_Profiling_SpaceHandle& space) {
  return std::strcmp(space.name, "Host") == 0 || std::strcmp(space.name, "CudaHostPinned") == 0;
}

void on_deep_copy(Kokkos_Profiling_SpaceHandle dst, const char*, const void*, Kokkos_Profiling_SpaceHandle src,
                  const char* src_name, const void*, std::uint64_t size) {
  if (!in_step || host_memory(dst) == host_memory(src)) return;
  // a fill of a View with one value moves no array ("Scalar"; "(none)" when given an execution space)
  if (src_name && (std::strcmp(src_name, "Scalar") == 0 || std::strcmp(src_name, "(none)") == 0)) return;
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
void reset_peak() {
  std::lock_guard<std::mutex> lock(labels_mutex);
  peak = held.load();
  record_peak_labels();
}

std::vector<std::pair<std::string, std::int64_t>> peak_by_label() {
  std::lock_guard<std::mutex> lock(labels_mutex);
  std::vector<std::pair<std::string, std::int64_t>> out(at_peak.begin(), at_peak.end());
  std::stable_sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
  return out;
}
void begin_step() { in_step = true; }
void end_step() { in_step = false; }
std::int64_t step_copies() { return copies; }
std::int64_t step_copy_bytes() { return copy_bytes; }

}  // namespace bagnold::memory
