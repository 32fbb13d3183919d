#pragma once
// The base and the initial pile of a scene that brings no data file (the paper's "Simulation
// Methodology"): frozen base grains are type 2, flowing grains type 1, masses (diameter)^3 so a
// grain of diameter 1 has mass 1 (the 2D grains are the paper's projected spheres).
#include <cstdint>
#include <random>
#include <string>

#include "scene/InitialState.hpp"
#include "scene/Scene.hpp"

namespace bagnold {

// What the base turned out to be, for summary.txt and the tests.
struct BaseReport {
  std::string kind;
  long grains = 0;
  double top = 0;        // highest point of a base grain: the pile starts above it
  double thickness = 0;  // spread of the base grains' centres in z
  // Area fraction of horizontal cuts: through the centres for a monolayer; for a random packing
  // the mean over the slab the base was cut from (its volume fraction there, all grains counted).
  double areal_fraction = 0;
  double coverage = 0;    // projected area (3D) or length (2D) of the base grains per base area (or length)
  long settle_steps = 0;  // random packing: steps its settling run took
};

// A BaseReport without its kind, as plain data: one checkpoint record, or one broadcast.
struct BaseNumbers {
  long grains = 0, settle_steps = 0;
  double top = 0, thickness = 0, areal_fraction = 0, coverage = 0;
  static BaseNumbers of(const BaseReport& b) {
    return {b.grains, b.settle_steps, b.top, b.thickness, b.areal_fraction, b.coverage};
  }
  BaseReport report(const std::string& kind) const {
    BaseReport b;
    b.kind = kind, b.grains = grains, b.settle_steps = settle_steps, b.top = top, b.thickness = thickness;
    b.areal_fraction = areal_fraction, b.coverage = coverage;
    return b;
  }
};

// Deterministic on every platform: raw 64-bit draws only (the standard distributions are not).
class SceneRandom {
 public:
  explicit SceneRandom(std::uint64_t seed) : engine_(seed) {}
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }  // [0, 1)
  double normal();                                                               // Box-Muller
  std::uint64_t below(std::uint64_t n) { return engine_() % n; }
  // The engine's state as text, and back: one rank's draws continue on the others.
  std::string state() const;
  void set_state(const std::string& text);

 private:
  std::mt19937_64 engine_;
};

// An empty periodic box for the scene's pile dimensions (y is flat in 2D).
Box scene_box(const Scene& scene, double z_lo, double z_hi);

// Frozen base grains (type 2) of a row / square lattice or a disordered monolayer, centres at
// z = 0; none for a flat wall (the wall is the plane z = 0, a force, not grains).
HostParticles lattice_base(const Scene& scene, BaseKind kind, double diameter, SceneRandom& random);

// Keep the grains whose centres lie in [z_from, z_from + thickness), shifted down by z_from,
// frozen, renumbered from 1: a slice of a packing becomes a base.
HostParticles slice_as_base(const HostParticles& packing, double z_from, double thickness);

// The grains of a dilute gas above `floor_top`, to settle into the packing a base is cut from.
void add_gas(const Scene& scene, double floor_top, long count, double diameter, SceneRandom& random, HostParticles& p);

// The pile on top of the base: a randomly diluted simple-cubic (3D) or a triangular (2D) lattice,
// its grains numbered from first_gid (0: after p's). Only the pile's grains [keep_first, keep_first + keep_count)
// are added (count -1: all), with the same draws for every grain, so that ranks that each add
// their own range make the same pile as one that adds it all; box.hi z fits the whole pile.
void add_lattice_pile(const Scene& scene, double base_top, SceneRandom& random, HostParticles& p,
                      GlobalId first_gid = 0, long keep_first = 0, long keep_count = -1);

// Exact volume fraction (area in 2D) of grain material between z_lo and z_hi, moving grains only.
double slab_areal_fraction(const Scene& scene, const HostParticles& p, double z_lo, double z_hi);

BaseReport describe_base(const Scene& scene, const HostParticles& base, const std::string& kind);

}  // namespace bagnold
