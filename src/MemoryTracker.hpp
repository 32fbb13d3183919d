#pragma once
// Bytes held in Kokkos allocations (every View of particles, lists, history and scratch), current
// and peak, through Kokkos's tool hooks: what `summary.txt` reports per grain. Host containers
// (the scene, the starting state before it is copied to Views, output buffers) are not counted.
#include <cstdint>

namespace bagnold::memory {

void start_tracking();       // after Kokkos::initialize; harmless to call twice
bool tracking();
std::int64_t current_bytes();
std::int64_t peak_bytes();
void reset_peak();           // the peak from now on starts at the current holding

}  // namespace bagnold::memory
