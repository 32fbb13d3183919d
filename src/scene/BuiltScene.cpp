#include "scene/BuiltScene.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace bagnold {

double SceneRandom::normal() {
  const double u1 = 1.0 - uniform();  // (0, 1]
  const double u2 = uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

std::string SceneRandom::state() const {
  std::ostringstream out;
  out << engine_;
  return out.str();
}

void SceneRandom::set_state(const std::string& text) {
  std::istringstream in(text);
  in >> engine_;
}

Box scene_box(const Scene& scene, double z_lo, double z_hi) {
  Box b;
  b.lo[0] = 0;
  b.hi[0] = scene.pile.length;
  if (scene.dimension == 3) {
    b.lo[1] = 0;
    b.hi[1] = scene.pile.width;
  } else {
    b.lo[1] = -0.5;  // a 2D scene lives in the plane y = 0
    b.hi[1] = 0.5;
  }
  b.lo[2] = z_lo;
  b.hi[2] = z_hi;
  b.periodic[0] = true;
  b.periodic[1] = scene.dimension == 3;
  b.periodic[2] = false;
  return b;
}

namespace {

// Built states number their grains 1..n in the order they are added.
GlobalId next_id(const HostParticles& p) { return static_cast<GlobalId>(p.size()) + 1; }

void add_grain(HostParticles& p, int type, double diameter, std::array<double, 3> x, GlobalId id = 0) {
  p.add(id > 0 ? id : next_id(p), type, 0.5 * diameter, diameter * diameter * diameter, x);
  p.frozen.back() = type == 2;
}

// Sites per row that fit `spacing` apart in a periodic length: at least one.
int sites_along(double length, double spacing) {
  return std::max(1, static_cast<int>(std::floor(length / spacing + 1e-9)));
}

// Points in a periodic plane (or line, when ly = 0) binned in cells at least `reach` wide, for
// the distance to the nearest point within reach (beyond it: "far", 1e300).
class PlaneBins {
 public:
  PlaneBins(double lx, double ly, double reach)
      : lx_(lx),
        ly_(ly),
        nx_(std::max(1, static_cast<int>(lx / reach))),
        ny_(ly > 0 ? std::max(1, static_cast<int>(ly / reach)) : 1),
        cells_(static_cast<size_t>(nx_) * ny_) {}
  void insert(double x, double y) { cells_[cell(x, y)].push_back({x, y}); }
  double nearest2(double x, double y) const {
    const int cx = cell_x(x), cy = cell_y(y);
    double best = 1e300;
    for (int a = -1; a <= 1; ++a)
      for (int b = (ly_ > 0 ? -1 : 0); b <= (ly_ > 0 ? 1 : 0); ++b) {
        const int i = ((cx + a) % nx_ + nx_) % nx_, j = ((cy + b) % ny_ + ny_) % ny_;
        if (nx_ < 3 && a != 0 && (nx_ == 1 || a == 1)) continue;  // a cell seen twice is seen once
        if (ny_ < 3 && b != 0 && (ny_ == 1 || b == 1)) continue;
        for (const auto& q : cells_[static_cast<size_t>(j) * nx_ + i]) {
          double dx = x - q[0], dy = y - q[1];
          dx -= lx_ * std::round(dx / lx_);
          if (ly_ > 0) dy -= ly_ * std::round(dy / ly_);
          best = std::min(best, dx * dx + dy * dy);
        }
      }
    return best;
  }

 private:
  int cell_x(double x) const { return ((static_cast<int>(std::floor(x / lx_ * nx_)) % nx_) + nx_) % nx_; }
  int cell_y(double y) const { return ly_ > 0 ? ((static_cast<int>(std::floor(y / ly_ * ny_)) % ny_) + ny_) % ny_ : 0; }
  size_t cell(double x, double y) const { return static_cast<size_t>(cell_y(y)) * nx_ + cell_x(x); }
  double lx_, ly_;
  int nx_, ny_;
  std::vector<std::vector<std::array<double, 2>>> cells_;
};

}  // namespace

HostParticles lattice_base(const Scene& scene, BaseKind kind, double diameter, SceneRandom& random) {
  HostParticles p;
  p.box = scene_box(scene, -diameter, diameter);
  const double lx = scene.pile.length, ly = scene.pile.width;
  const bool three_d = scene.dimension == 3;
  if (kind == BaseKind::Row) {
    // touching spheres; a length that is not a multiple of the diameter spreads them slightly apart
    const int nx = std::max(1, static_cast<int>(std::floor(lx / diameter + 1e-9)));
    const int ny = three_d ? std::max(1, static_cast<int>(std::floor(ly / diameter + 1e-9))) : 1;
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        add_grain(p, 2, diameter, {(i + 0.5) * lx / nx, three_d ? (j + 0.5) * ly / ny : 0.0, 0.0});
  } else if (kind == BaseKind::DisorderedMonolayer) {
    // random sequential addition in the plane, up to the requested coverage
    const double area = three_d ? lx * ly : lx;
    const double one = three_d ? M_PI * diameter * diameter / 4 : diameter;
    const long target = std::lround(scene.base.coverage * area / one);
    std::vector<std::array<double, 2>> placed;
    const double pass = 0.5 * (diameter + scene.pile.diameter);
    PlaneBins bins(lx, three_d ? ly : 0.0, std::max(diameter, pass));
    long attempts = 0;
    const long max_attempts = 2000 * std::max(1L, target);
    while (static_cast<long>(placed.size()) < target && attempts++ < max_attempts) {
      const double x = random.uniform() * lx, y = three_d ? random.uniform() * ly : 0.0;
      if (bins.nearest2(x, y) < diameter * diameter) continue;
      placed.push_back({x, y});
      bins.insert(x, y);
    }
    if (static_cast<long>(placed.size()) < target) {
      std::ostringstream why;
      why << "random sequential addition placed only " << placed.size() << " of " << target
          << " base grains; lower base.coverage (the jamming limit is about " << (three_d ? 0.547 : 0.747) << ")";
      scene.fail("base.coverage", why.str());
    }
    // Then fill every hole a flowing grain could fall through: a point farther than
    // (d_base + d_pile)/2 from every base centre. A grid of spacing h visited in random order
    // finds each hole's neighbourhood; a finer local search finds its widest point.
    const double h = 0.1 * std::min(diameter, scene.pile.diameter);
    const long gx = static_cast<long>(std::ceil(lx / h)), gy = three_d ? static_cast<long>(std::ceil(ly / h)) : 1;
    std::vector<long> order(gx * gy);
    for (long k = 0; k < gx * gy; ++k) order[k] = k;
    for (long k = gx * gy - 1; k > 0; --k) std::swap(order[k], order[random.below(k + 1)]);
    for (long k : order) {
      const double x0 = (k % gx + 0.5) * lx / gx, y0 = three_d ? (k / gx + 0.5) * ly / gy : 0.0;
      if (bins.nearest2(x0, y0) < (pass - 1.5 * h) * (pass - 1.5 * h)) continue;
      double bx = x0, by = y0, best = -1;
      const int m = 20;
      for (int a = -m; a <= m; ++a)
        for (int b = (three_d ? -m : 0); b <= (three_d ? m : 0); ++b) {
          const double x = x0 + a * 1.5 * h / m, y = y0 + b * 1.5 * h / m;
          const double r2 = bins.nearest2(x, y);
          if (r2 > best) best = r2, bx = x, by = y;
        }
      if (best < pass * pass) continue;
      if (best < diameter * diameter) {
        std::ostringstream why;
        why << "the disordered monolayer has a hole near (" << bx << ", " << by
            << ") that a flowing grain can fall through"
            << " but a base grain cannot fill; use base grains at least as large as the flowing ones";
        scene.fail("base.diameter", why.str());
      }
      bx -= lx * std::floor(bx / lx);
      if (three_d) by -= ly * std::floor(by / ly);
      placed.push_back({bx, by});
      bins.insert(bx, by);
    }
    for (const auto& q : placed) add_grain(p, 2, diameter, {q[0], q[1], 0.0});
  }
  return p;
}

HostParticles slice_as_base(const HostParticles& packing, double z_from, double thickness) {
  HostParticles base;
  base.box = packing.box;
  for (size_t i = 0; i < packing.size(); ++i) {
    if (packing.frozen[i]) continue;
    const double z = packing.x[i][2];
    if (z < z_from || z >= z_from + thickness) continue;
    add_grain(base, 2, 2.0 * packing.radius[i], {packing.x[i][0], packing.x[i][1], z - z_from});
  }
  return base;
}

void add_gas(const Scene& scene, double floor_top, long count, double diameter, SceneRandom& random, HostParticles& p) {
  const bool three_d = scene.dimension == 3;
  const double a = 1.1 * diameter;
  const int nx = sites_along(scene.pile.length, a), ny = three_d ? sites_along(scene.pile.width, a) : 1;
  const double ax = scene.pile.length / nx, ay = three_d ? scene.pile.width / ny : 0.0;
  for (long k = 0; k < count; ++k) {
    const long layer = k / (nx * ny), in_layer = k % (nx * ny);
    const double x = (in_layer % nx + 0.5) * ax, y = three_d ? (in_layer / nx + 0.5) * ay : 0.0;
    add_grain(p, 1, diameter, {x, y, floor_top + 0.5 * a + layer * a});
    p.v.back() = {0.2 * random.normal(), three_d ? 0.2 * random.normal() : 0.0, 0.2 * random.normal()};
  }
}

void add_lattice_pile(const Scene& scene, double base_top, SceneRandom& random, HostParticles& p, GlobalId first_gid,
                      long keep_first, long keep_count) {
  const PileSettings& pile = scene.pile;
  const bool three_d = scene.dimension == 3;
  const long n = pile.count(scene.dimension);
  const double d = pile.diameter;
  const double a = pile.spacing * d;
  const double z0 = base_top + 0.5 * a;
  std::vector<std::array<double, 3>> sites;
  if (three_d) {
    const int nx = sites_along(pile.length, a), ny = sites_along(pile.width, a);
    const double ax = pile.length / nx, ay = pile.width / ny;
    const long per_layer = static_cast<long>(nx) * ny;
    const long layers = static_cast<long>(std::ceil(n / (pile.occupancy * per_layer) - 1e-9));
    for (long k = 0; k < std::max(1L, layers); ++k)
      for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) sites.push_back({(i + 0.5) * ax, (j + 0.5) * ay, z0 + k * a});
    while (static_cast<long>(sites.size()) < n)  // occupancy 1 with a partial last layer
      for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) sites.push_back({(i + 0.5) * ax, (j + 0.5) * ay, z0 + layers * a});
  } else {
    // triangular: rows a sqrt(3)/2 apart, every other row shifted by half a spacing
    const int nx = sites_along(pile.length, a);
    const double ax = pile.length / nx, row = ax * std::sqrt(3.0) / 2.0;
    const long rows = static_cast<long>(std::ceil(n / (pile.occupancy * nx) - 1e-9));
    for (long k = 0; k < std::max(1L, rows); ++k)
      for (int i = 0; i < nx; ++i) sites.push_back({(i + 0.5 + 0.5 * (k % 2)) * ax, 0.0, z0 + k * row});
  }
  // random dilution: a partial Fisher-Yates shuffle picks n sites; the rest stay empty
  for (long k = 0; k < n; ++k) std::swap(sites[k], sites[k + random.below(sites.size() - k)]);
  sites.resize(n);
  std::sort(sites.begin(), sites.end(), [](const auto& s, const auto& t) {
    return s[2] != t[2] ? s[2] < t[2] : s[1] != t[1] ? s[1] < t[1] : s[0] < t[0];
  });
  const long keep_last = keep_count < 0 ? n : keep_first + keep_count;
  if (first_gid == 0) first_gid = next_id(p);
  double z_hi = p.box.hi[2];
  for (const auto& x : p.x) z_hi = std::max(z_hi, x[2] + d);
  for (long k = 0; k < n; ++k) {
    const bool kept = k >= keep_first && k < keep_last;
    if (kept) add_grain(p, 1, d, sites[k], first_gid + k);
    z_hi = std::max(z_hi, sites[k][2] + d);
    if (pile.velocity_spread > 0) {  // (drawn for every grain, kept or not)
      const double vx = pile.velocity_spread * random.normal();
      const double vy = three_d ? pile.velocity_spread * random.normal() : 0.0;
      const double vz = pile.velocity_spread * random.normal();
      if (kept) p.v.back() = {vx, vy, vz};
    }
  }
  p.box.hi[2] = z_hi;
}

double slab_areal_fraction(const Scene& scene, const HostParticles& p, double z_lo, double z_hi) {
  const bool three_d = scene.dimension == 3;
  double inside = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    if (p.frozen[i]) continue;
    const double r = p.radius[i], zc = p.x[i][2];
    const double a = std::max(z_lo, zc - r) - zc, b = std::min(z_hi, zc + r) - zc;
    if (b <= a) continue;
    if (three_d) {
      inside += M_PI * (r * r * (b - a) - (b * b * b - a * a * a) / 3.0);  // integral of pi (r^2 - u^2) du
    } else {                                                               // integral of 2 sqrt(r^2 - u^2) du
      auto F = [r](double u) {
        return u * std::sqrt(std::max(0.0, r * r - u * u)) + r * r * std::asin(std::clamp(u / r, -1.0, 1.0));
      };
      inside += F(b) - F(a);
    }
  }
  const double area = three_d ? scene.pile.length * scene.pile.width : scene.pile.length;
  return inside / (area * (z_hi - z_lo));
}

BaseReport describe_base(const Scene& scene, const HostParticles& base, const std::string& kind) {
  BaseReport r;
  r.kind = kind;
  r.grains = static_cast<long>(base.size());
  if (base.size() == 0) return r;
  double zlo = 1e300, zhi = -1e300, top = -1e300, projected = 0, cut = 0;
  const bool three_d = scene.dimension == 3;
  for (size_t i = 0; i < base.size(); ++i) {
    const double rr = base.radius[i], z = base.x[i][2];
    zlo = std::min(zlo, z);
    zhi = std::max(zhi, z);
    top = std::max(top, z + rr);
    projected += three_d ? M_PI * rr * rr : 2.0 * rr;
  }
  for (size_t i = 0; i < base.size(); ++i) {  // the cut through the mean centre height
    const double rr = base.radius[i], u = base.x[i][2] - 0.5 * (zlo + zhi);
    if (std::fabs(u) < rr) cut += three_d ? M_PI * (rr * rr - u * u) : 2.0 * std::sqrt(rr * rr - u * u);
  }
  const double area = three_d ? scene.pile.length * scene.pile.width : scene.pile.length;
  r.top = top;
  r.thickness = zhi - zlo;
  r.areal_fraction = cut / area;
  r.coverage = projected / area;
  return r;
}

}  // namespace bagnold
