#pragma once
// Bytes held in Kokkos allocations (every View of particles, lists, history and scratch), current
// and peak, through Kokkos's tool hooks: what `summary.txt` reports per grain. Host containers
// (the scene, the starting state before it is copied to Views, output buffers) are not counted.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace bagnold::memory {

// After Kokkos::initialize; harmless to call twice. From then on each host allocation's 2 MiB-aligned
// interior is also advised onto transparent huge pages (MemoryTracker.cpp says why).
void start_tracking();
bool tracking();
std::int64_t current_bytes();
std::int64_t peak_bytes();
void reset_peak();  // the peak from now on starts at the current holding
// What was held at the peak, summed by View label, largest first.
std::vector<std::pair<std::string, std::int64_t>> peak_by_label();

// Deep copies that cross between host and device memory, counted only inside a step (between
// begin_step and end_step): summary.txt's host_device_copies, which on a GPU must stay 0, output
// being all that is copied. Filling a device View with a value moves no array and is not counted;
// a reduction into a host scalar (the skin check's one a step) is no deep copy and is not seen.
void begin_step();
void end_step();
std::int64_t step_copies();
std::int64_t step_copy_bytes();

}  // namespace bagnold::memory
