#pragma once
// A host-side particle state: what a reader produces and what output writes.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "kernels/Box.hpp"
#include "kernels/GlobalId.hpp"

namespace bagnold {

struct HostParticles {
  Box box;
  std::vector<std::array<double, 3>> x, v, omega;
  std::vector<std::array<int, 3>> image;
  std::vector<double> radius, mass;
  std::vector<int> type;
  std::vector<GlobalId> gid;
  std::vector<std::uint8_t> frozen;
  std::vector<long> source_line;  // line in the file each particle came from (0 when made in code)

  size_t size() const { return x.size(); }
  void add(GlobalId id, int t, double r, double m, std::array<double, 3> pos) {
    gid.push_back(id);
    type.push_back(t);
    radius.push_back(r);
    mass.push_back(m);
    x.push_back(pos);
    v.push_back({0, 0, 0});
    omega.push_back({0, 0, 0});
    image.push_back({0, 0, 0});
    frozen.push_back(0);
    source_line.push_back(0);
  }
};

}  // namespace bagnold
