#pragma once
// How many ranks go along x and along y: the scene's run.decomposition, or the split that sends
// the fewest ghost grains between ranks. A block narrower than the neighbor cutoff would need
// ghosts from beyond its neighbors, so such a split is refused.
#include <array>
#include <cmath>
#include <sstream>

#include "kernels/Box.hpp"
#include "scene/Scene.hpp"

namespace bagnold {

inline std::array<int, 2> choose_decomposition(const Scene& scene, const Box& box, int n_ranks, double cut) {
  // one block in a direction needs nothing (the periodic box check covers it)
  auto fits = [&](int rx, int ry) {
    return (rx == 1 || box.length(0) / rx >= cut) && (ry == 1 || box.length(1) / ry >= cut);
  };
  const std::vector<int>& given = scene.run.decomposition;
  if (!given.empty()) {
    std::ostringstream why;
    if (given[0] * given[1] != n_ranks) {
      why << "[" << given[0] << ", " << given[1] << "] makes " << given[0] * given[1] << " blocks, the run has "
          << n_ranks << " ranks";
      scene.fail("run.decomposition", why.str());
    }
    if (!fits(given[0], given[1])) {
      why << "[" << given[0] << ", " << given[1] << "] cuts the " << box.length(0) << " x " << box.length(1)
          << " box into blocks narrower than the neighbor cutoff " << cut;
      scene.fail("run.decomposition", why.str());
    }
    return {given[0], given[1]};
  }
  // ghost grains crossing ranks per block, up to the common factor (height x density x cut)
  std::array<int, 2> best{0, 0};
  double best_cost = INFINITY;
  for (int rx = 1; rx <= n_ranks; ++rx) {
    if (n_ranks % rx != 0) continue;
    const int ry = n_ranks / rx;
    if ((scene.dimension == 2 && ry != 1) || !fits(rx, ry)) continue;
    const double cost = (rx > 1 ? box.length(1) / ry : 0.0) + (ry > 1 ? box.length(0) / rx : 0.0);
    if (cost < best_cost * (1 - 1e-12)) best_cost = cost, best = {rx, ry};
  }
  if (best[0] == 0) {
    std::ostringstream why;
    why << "the " << box.length(0) << " x " << box.length(1) << " box cannot be split into " << n_ranks
        << " blocks at least the neighbor cutoff (" << cut << ") wide; use fewer ranks";
    scene.fail("run.decomposition", why.str());
  }
  return best;
}

}  // namespace bagnold
