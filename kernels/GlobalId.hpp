#pragma once
// Global particle id: the key of contact history (Kokkos-free, so host-only code can use it).
#include <cstdint>

namespace bagnold {
using GlobalId = std::int64_t;
}
