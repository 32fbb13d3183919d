#pragma once
// Kokkos Views in checkpoints: the first `rows` rows, element by element in row-major order, so
// a checkpoint does not depend on the backend's layout (CUDA's LayoutLeft, OpenMP's LayoutRight).
#include <Kokkos_Core.hpp>
#include <string>
#include <vector>

#include "io/Checkpoint.hpp"

namespace bagnold {

template <class View>
void put_view(CheckpointWriter& w, const std::string& name, const View& view, int rows) {
  using T = typename View::non_const_value_type;
  auto h = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), view);
  std::vector<T> flat;
  if constexpr (View::rank == 1) {
    for (int i = 0; i < rows; ++i) flat.push_back(h(i));
  } else {
    for (int i = 0; i < rows; ++i)
      for (int d = 0; d < static_cast<int>(h.extent(1)); ++d) flat.push_back(h(i, d));
  }
  w.put(name, flat);
}

// Fills the first rows of `view` (resized to at least `capacity` rows); returns the row count.
template <class View>
int get_view(const CheckpointReader& r, const std::string& name, View& view, int capacity = 0) {
  using T = typename View::non_const_value_type;
  const std::vector<T> flat = r.get<T>(name);
  const int width = View::rank == 1 ? 1 : static_cast<int>(view.extent(1));  // static extent: known even unallocated
  const int rows = static_cast<int>(flat.size()) / width;
  const int need = std::max(rows, capacity);
  if (static_cast<int>(view.extent(0)) < need) Kokkos::resize(view, need);
  auto h = Kokkos::create_mirror_view(view);
  Kokkos::deep_copy(h, view);
  if constexpr (View::rank == 1) {
    for (int i = 0; i < rows; ++i) h(i) = flat[i];
  } else {
    for (int i = 0; i < rows; ++i)
      for (int d = 0; d < width; ++d) h(i, d) = flat[static_cast<size_t>(i) * width + d];
  }
  Kokkos::deep_copy(view, h);
  return rows;
}

}  // namespace bagnold
