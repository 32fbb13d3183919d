// Depth profiles and the stress tensor against hand calculations and conservation laws:
//  - packing fraction of a simple-cubic lattice: pi d^3 / 6 a^3 in every bin that holds whole
//    lattice periods (exact geometry), and with the Gaussian kernel;
//  - an imposed linear shear v_x = rate (z - z0): v_x at each layer, d v_x/dz = rate, and no
//    kinetic stress or temperature (every grain of a bin moves with the bin's mean);
//  - kinetic stress of a gas of known velocities over two samples: the time-averaged bin velocity
//    is subtracted, not each sample's;
//  - contact stress of one pair (moving-moving and moving-frozen) against r_ij F_ij split by the
//    length of the branch vector in each bin;
//  - a pile at rest: sigma_zz of every bin equals the weight above the cut, averaged over the
//    bin (momentum balance), and the Gaussian profile equals that weight convolved with its kernel;
//  - granular temperature and coordination of a settling pile, binned and Gaussian, against a
//    brute-force count over every pair;
//  - checkpoint and restart: 2N steps and N + restart + N steps give bit-identical states.
#include <cstdio>
#include <filesystem>

#include "engine/BuildInitialState.hpp"
#include "engine/ProfileSampler.hpp"
#include "TestHarness.hpp"

namespace bagnold::test {

template <class T>
class Profiles : public ::testing::Test {};
TYPED_TEST_SUITE(Profiles, Backends, BackendName);

namespace {

ProfileGridShape bins(double z_lo, double width, int n, int dim = 3) {
  ProfileGridShape g;
  g.z_lo = z_lo;
  g.bin_width = width;
  g.n_bins = n;
  g.dim = dim;
  return g;
}

ProfileSettings sampling(bool stress) {
  ProfileSettings s;
  s.sample_every = 1;
  s.window = 1e9;
  s.stress = stress;
  return s;
}

// One sample of the grains as they stand (no step).
template <class ExecSpace>
ProfileWindow sample_now(Simulation<ExecSpace>& sim, const ProfileGridShape& g, double area) {
  ProfileSampler<ExecSpace> sampler(sampling(false), g, area);
  sampler.start(0.0);
  sampler.sample(sim.state());
  return sampler.finish_window(1.0, 0.0, g.dim);
}

// A simple-cubic lattice of spacing a, layers at z = 1, 2, ..., layers, in an n x n periodic box.
HostParticles cubic_lattice(int n, int layers, double a, double d) {
  HostParticles p = empty_box(n * a, n * a, layers * a + 10.0);
  GlobalId id = 1;
  for (int k = 1; k <= layers; ++k)
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) add_sphere(p, id++, {(i + 0.5) * a, (j + 0.5) * a, k * a}, {0, 0, 0}, d);
  return p;
}

double sigma(const std::vector<double>& t, int bin, int a, int b) { return t[9 * bin + 3 * a + b]; }

}  // namespace

TYPED_TEST(Profiles, LatticePackingFractionIsExact) {
  const double a = 1.0, d = 0.9;
  Simulation<TypeParam> sim(plain_scene(), cubic_lattice(6, 8, a, d));
  const double expected = M_PI * d * d * d / 6.0 / (a * a * a);
  const double area = 36.0;
  // bins of half a period, aligned with the layers, and whole periods at an arbitrary offset
  const ProfileWindow half = sample_now(sim, bins(0.5, 0.5, 20), area);
  for (size_t b = 0; b < half.n_bins(); ++b)
    if (half.z[b] > 1.5 && half.z[b] < 8.0) EXPECT_NEAR(half.phi[b], expected, 1e-12) << "bin at z = " << half.z[b];
  const ProfileWindow shifted = sample_now(sim, bins(0.73, 1.0, 10), area);
  for (size_t b = 0; b < shifted.n_bins(); ++b)
    if (shifted.z[b] > 1.5 && shifted.z[b] < 7.5)
      EXPECT_NEAR(shifted.phi[b], expected, 1e-12) << "bin at z = " << shifted.z[b];
  // the lattice's total volume, whatever the bins: N pi d^3 / 6
  double total = 0;
  for (size_t b = 0; b < half.n_bins(); ++b) total += half.phi[b] * area * 0.5;
  EXPECT_NEAR(total, 288 * M_PI * d * d * d / 6.0, 1e-9);
  // a Gaussian kernel as wide as the spacing smooths the layers away (first Fourier mode
  // 2 exp(-2 pi^2) ~ 5e-9) far from the lattice's ends (7.5 kernel widths from the middle)
  Simulation<TypeParam> tall(plain_scene(), cubic_lattice(6, 16, a, d));
  ProfileGridShape smooth = bins(0.0, 0.25, 80);
  smooth.gaussian = true;
  smooth.width = 1.0;
  const ProfileWindow g = sample_now(tall, smooth, area);
  int checked = 0;
  for (size_t b = 0; b < g.n_bins(); ++b)
    if (g.z[b] > 8.0 && g.z[b] < 9.0) {
      EXPECT_NEAR(g.phi[b], expected, 1e-7) << "point z = " << g.z[b];
      ++checked;
    }
  EXPECT_EQ(checked, 4);
}

TYPED_TEST(Profiles, DiscAreaInTwoDimensions) {
  Scene scene = plain_scene();
  scene.dimension = 2;
  HostParticles p = empty_box(10, 1, 10);
  p.box.periodic[1] = false;
  add_sphere(p, 1, {5.0, 0.0, 3.3});
  Simulation<TypeParam> sim(scene, p);
  const ProfileWindow w = sample_now(sim, bins(2.0, 0.25, 12, 2), 10.0);
  double total = 0;
  for (size_t b = 0; b < w.n_bins(); ++b) total += w.phi[b] * 10.0 * 0.25;
  EXPECT_NEAR(total, M_PI * 0.25, 1e-12);  // the disc's area, split exactly
  // bin 5 is [3.25, 3.5]: the strip from 0.05 below to 0.2 above the centre, by the chord integral
  const double r = 0.5;
  auto F = [r](double q) { return q * std::sqrt(r * r - q * q) + r * r * std::asin(q / r); };
  EXPECT_NEAR(w.phi[5] * 10.0 * 0.25, F(0.2) - F(-0.05), 1e-12);
}

TYPED_TEST(Profiles, ImposedLinearShear) {
  const double rate = 0.37, z0 = 0.4;
  HostParticles p = cubic_lattice(5, 8, 1.0, 0.8);  // no contacts
  for (size_t i = 0; i < p.size(); ++i) p.v[i] = {rate * (p.x[i][2] - z0), 0.0, 0.0};
  Simulation<TypeParam> sim(plain_scene(), p);
  const ProfileWindow w = sample_now(sim, bins(0.5, 1.0, 10), 25.0);  // bin centres at the layers
  for (size_t b = 0; b < 8; ++b) {
    EXPECT_NEAR(w.vx[b], rate * (w.z[b] - z0), 1e-12);
    EXPECT_NEAR(w.shear_rate[b], rate, 1e-12);
    EXPECT_NEAR(w.T_x[b], 0.0, 1e-12);
    EXPECT_NEAR(sigma(w.stress_kinetic, b, 0, 0), 0.0, 1e-12);
    EXPECT_EQ(w.number[b], 25.0);
  }
  EXPECT_TRUE(std::isnan(w.vx[9]));  // an empty bin has no velocity
}

TYPED_TEST(Profiles, KineticStressSubtractsTheTimeAveragedVelocity) {
  HostParticles p = empty_box(10, 10, 10);
  const std::vector<std::array<double, 3>> first = {{2.0, 0.5, -0.3}, {0.0, -0.5, 0.1}, {1.0, 0.2, 0.4}};
  const std::vector<std::array<double, 3>> second = {{-1.0, 0.1, 0.0}, {-2.0, 0.3, -0.2}, {0.0, -0.4, 0.5}};
  for (int k = 0; k < 3; ++k) add_sphere(p, k + 1, {1.0 + 3.0 * k, 5.0, 5.2}, first[k]);
  Simulation<TypeParam> sim(plain_scene(), p);
  const ProfileGridShape g = bins(5.0, 1.0, 1);
  ProfileSampler<TypeParam> sampler(sampling(false), g, 100.0);
  sampler.start(0.0);
  sampler.sample(sim.state());
  auto v = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), sim.state().particles.v);
  auto gid = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), sim.state().particles.gid);
  for (int i = 0; i < 3; ++i)
    for (int d = 0; d < 3; ++d) v(i, d) = second[gid(i) - 1][d];
  Kokkos::deep_copy(sim.state().particles.v, v);
  sampler.sample(sim.state());
  const ProfileWindow w = sampler.finish_window(1.0, 0.0, 3);
  const double m = M_PI / 6.0, volume = 100.0;
  double mean[3] = {0, 0, 0};
  for (const auto* set : {&first, &second})
    for (const auto& u : *set)
      for (int d = 0; d < 3; ++d) mean[d] += u[d] / 6.0;
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR((a == 0 ? w.vx : a == 1 ? w.vy : w.vz)[0], mean[a], 1e-14);
    for (int b = 0; b < 3; ++b) {
      double expected = 0;
      for (const auto* set : {&first, &second})
        for (const auto& u : *set) expected += m * (u[a] - mean[a]) * (u[b] - mean[b]);
      expected /= volume * 2;  // two samples
      EXPECT_NEAR(sigma(w.stress_kinetic, 0, a, b), expected, 1e-14) << a << b;
    }
  }
  // the per-sample means (+1 and -1 in x) are part of the fluctuation about the window's mean
  EXPECT_GT(sigma(w.stress_kinetic, 0, 0, 0), m * 3 * 0.9 / volume);
}

namespace {
// One step of a pair in contact with the stress sink on; returns the window and the pair's state.
template <class ExecSpace>
void check_pair_stress(bool frozen_lower) {
  Scene scene = plain_scene(2e5, 0.0, 0.0);
  HostParticles p = empty_box(10, 10, 10);
  add_sphere(p, 1, {5.0, 5.0, 2.0}, {0, 0, 0}, 1.0, frozen_lower ? 2 : 1);
  add_sphere(p, 2, {5.3, 5.1, 2.0 + 0.93}, {0, 0, 0});
  if (frozen_lower) scene.particles.frozen_types = {2};
  Simulation<ExecSpace> sim(scene, p);
  const ProfileGridShape g = bins(1.5, 0.2, 10);
  ProfileSampler<ExecSpace> sampler(sampling(true), g, 100.0);
  sampler.start(0.0);
  sim.step(sampler.stress_sink());
  sampler.sample(sim.state());
  const ProfileWindow w = sampler.finish_window(1.0, 0.0, 3);
  const HostParticles h = sim.to_host();
  const size_t up = h.gid[0] == 2 ? 0 : 1, low = 1 - up;
  double del[3], r2 = 0;
  for (int d = 0; d < 3; ++d) del[d] = h.x[up][d] - h.x[low][d], r2 += del[d] * del[d];
  const double r = std::sqrt(r2), fn = 2e5 * (1.0 - r);  // Model L, no damping, no friction
  const double z_low = h.x[low][2], z_up = h.x[up][2];
  double total_zz = 0;
  for (int b = 0; b < g.n_bins; ++b) {
    const double lo = g.z_lo + b * g.bin_width, hi = lo + g.bin_width;
    const double inside = std::max(0.0, std::min(hi, z_up) - std::max(lo, z_low)) / (z_up - z_low);
    for (int a = 0; a < 3; ++a)
      for (int c = 0; c < 3; ++c) {
        const double expected = inside * del[a] * fn * del[c] / r / (100.0 * g.bin_width);
        EXPECT_NEAR(sigma(w.stress_contact, b, a, c), expected, 1e-9 * std::abs(fn)) << "bin " << b << " " << a << c;
      }
    total_zz += sigma(w.stress_contact, b, 2, 2) * 100.0 * g.bin_width;
  }
  EXPECT_NEAR(total_zz, del[2] * fn * del[2] / r, 1e-9 * fn);  // nothing lost across bins
  EXPECT_GT(fn, 1000.0);
}
}  // namespace

TYPED_TEST(Profiles, PairContactStressByHand) { check_pair_stress<TypeParam>(false); }
TYPED_TEST(Profiles, PairWithFrozenGrainCountsOnce) { check_pair_stress<TypeParam>(true); }

namespace {
Scene resting_pile_scene() {
  Scene s = plain_scene(2e4, 120.0, 0.5);
  s.built = true;
  s.gravity = 1.0;
  s.base.kind = BaseKind::DisorderedMonolayer;
  s.pile.length = 6;
  s.pile.width = 6;
  s.pile.height = 4;
  s.particles.frozen_types = {2};
  s.run.dt = 4e-4;
  s.run.skin = 0.2;
  return s;
}
}  // namespace

TYPED_TEST(Profiles, PileAtRestCarriesItsWeight) {
  const Scene scene = resting_pile_scene();
  const InitialState initial = build_initial_state<TypeParam>(scene);
  Simulation<TypeParam> sim(scene, initial.particles);
  double ke = 1;
  for (int chunk = 0; chunk < 200 && ke > 1e-12; ++chunk) {
    sim.run(1000);
    const ThermoRow r = sim.thermo();
    ke = (r.ke_trans + r.ke_rot) / r.moving;
  }
  ASSERT_LT(ke, 1e-12) << "the pile did not come to rest";
  const double area = 36.0, floor = initial.base.top;
  const ProfileGridShape g = bins(floor, 0.25, 40);
  ProfileSampler<TypeParam> sampler(sampling(true), g, area);
  sampler.start(0.0);
  sim.step(sampler.stress_sink());
  sampler.sample(sim.state());
  const ProfileWindow w = sampler.finish_window(1.0, 0.0, 3);
  // Momentum balance at rest: the cut at height z carries the weight of the grains whose centre
  // is above it; a bin's stress is that averaged over the bin.
  const HostParticles h = sim.to_host();
  double bottom = 0;
  for (int b = 0; b < g.n_bins; ++b) {
    const double lo = g.z_lo + b * g.bin_width, hi = lo + g.bin_width;
    double weight = 0;
    for (size_t i = 0; i < h.size(); ++i)
      if (!h.frozen[i]) weight += h.mass[i] * std::max(0.0, std::min(h.x[i][2], hi) - lo) / g.bin_width;
    weight /= area;
    if (b == 0) bottom = weight;
    EXPECT_NEAR(sigma(w.stress, b, 2, 2), weight, 1e-4 * bottom) << "bin " << b << " at z = " << w.z[b];
  }
  EXPECT_GT(bottom, 2.0);  // about rho g H with H = 4: the test is not empty
  // The horizontal traction sigma_zx (r_z F_x) across a cut at height z is the net horizontal
  // force on the grains above it (g_x = 0 at theta = 0; pairs above the cut cancel by Newton's
  // third law): exactly, at any instant, not only at rest. At this rest (ke < 1e-12 per grain)
  // the residual is about 1e-4 of the weight, so it is compared with the grains' own forces
  // (reference: their sum, bin-averaged like the weight above), to rounding.
  // (sigma_xz, r_x F_z, need not vanish: friction can lock in shear between grains.)
  const auto& p = sim.state().particles;
  auto force = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.force);
  auto x = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.x);
  auto frozen = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.frozen);
  double largest = 0;
  for (int b = 0; b < g.n_bins; ++b) {
    const double lo = g.z_lo + b * g.bin_width, hi = lo + g.bin_width;
    double net_x = 0;
    for (int i = 0; i < p.n_owned; ++i)
      if (!frozen(i)) net_x += force(i, 0) * std::max(0.0, std::min(x(i, 2), hi) - lo) / g.bin_width;
    net_x /= area;
    largest = std::max(largest, std::abs(net_x));
    EXPECT_NEAR(sigma(w.stress, b, 2, 0), net_x, 1e-9 * bottom) << "bin " << b;
  }
  EXPECT_LT(largest, 1e-3 * bottom) << "the pile is at rest: the horizontal traction is a residual";

  // The Gaussian coarse-graining of the same pile (reference: the momentum balance above,
  // convolved with the kernel G of width w). A contact's branch vector is spread by the line
  // integral of G, so the smoothed sigma_zz at z is the integral over cuts z' of G(z - z') times
  // the weight above z': sum over moving grains of m g Phi((z_i - z) / w) / area, Phi the normal
  // distribution. Compared from 5 w above the floor, where the cuts below it (through the base,
  // which the balance does not hold for) weigh less than 3e-7.
  ProfileGridShape smooth = bins(floor, 0.25, 40);
  smooth.gaussian = true;
  smooth.width = 0.25;
  ProfileSampler<TypeParam> gauss(sampling(true), smooth, area);
  gauss.start(0.0);
  sim.step(gauss.stress_sink());
  gauss.sample(sim.state());
  const ProfileWindow gw = gauss.finish_window(1.0, 0.0, 3);
  const HostParticles now = sim.to_host();
  int compared = 0;
  for (int b = 0; b < smooth.n_bins; ++b) {
    if (gw.z[b] < floor + 5 * smooth.width) continue;
    double weight = 0;
    for (size_t i = 0; i < now.size(); ++i)
      if (!now.frozen[i]) weight += now.mass[i] * 0.5 * std::erfc((gw.z[b] - now.x[i][2]) / (smooth.width * M_SQRT2));
    weight /= area;
    EXPECT_NEAR(sigma(gw.stress, b, 2, 2), weight, 1e-4 * bottom) << "point " << b << " at z = " << gw.z[b];
    compared += weight > 0.1 * bottom;
  }
  EXPECT_GT(compared, 5) << "points inside the pile";
}

namespace {
// The window's temperature and coordination profiles by brute force, from the grains of each
// sample: every moving grain weighed into each bin by its centre (an indicator or the Gaussian
// kernel, cut at 5 w), T_a = sum w m (v_a - <v_a>)^2 / sum w m about the window's mass-weighted mean <v>, and
// the coordination as sum w c / sum w, c a grain's contacts counted over every pair closer than
// R_i + R_j (periodic images by the minimum-image rule).
struct BruteForceProfiles {
  std::vector<double> T[3], coordination;
};

BruteForceProfiles brute_force_profiles(const std::vector<HostParticles>& samples, const ProfileGridShape& g) {
  const int n = g.n_bins;
  auto weight = [&](int b, double z) {
    const double centre = g.z_lo + (b + 0.5) * g.bin_width;
    if (g.gaussian) {
      // the kernel reaches the bins within 5 w of the centre, as the samplers cut it
      const double reach = 5 * g.width;
      if (b < std::floor((z - reach - g.z_lo) / g.bin_width) || b > std::floor((z + reach - g.z_lo) / g.bin_width))
        return 0.0;
      const double s = (centre - z) / g.width;
      return g.bin_width * std::exp(-0.5 * s * s) / (g.width * std::sqrt(2 * M_PI));
    }
    return std::abs(z - centre) < 0.5 * g.bin_width ? 1.0 : 0.0;
  };
  std::vector<double> number(n, 0), mass(n, 0), contacts(n, 0), momentum(3 * n, 0);
  for (const HostParticles& h : samples)
    for (size_t i = 0; i < h.size(); ++i) {
      if (h.frozen[i]) continue;
      int c = 0;
      for (size_t j = 0; j < h.size(); ++j) {
        if (j == i) continue;
        const double radsum = h.radius[i] + h.radius[j];
        c += minimum_image_distance2(h.box, h.x[i], h.x[j]) < radsum * radsum;
      }
      for (int b = 0; b < n; ++b) {
        const double w = weight(b, h.x[i][2]);
        number[b] += w, mass[b] += w * h.mass[i], contacts[b] += w * c;
        for (int a = 0; a < 3; ++a) momentum[3 * b + a] += w * h.mass[i] * h.v[i][a];
      }
    }
  BruteForceProfiles out;
  out.coordination.assign(n, 0);
  for (int a = 0; a < 3; ++a) out.T[a].assign(n, 0);
  for (const HostParticles& h : samples)
    for (size_t i = 0; i < h.size(); ++i)
      if (!h.frozen[i])
        for (int b = 0; b < n; ++b)
          for (int a = 0; a < 3; ++a) {
            const double dv = h.v[i][a] - momentum[3 * b + a] / mass[b];
            out.T[a][b] += weight(b, h.x[i][2]) * h.mass[i] * dv * dv;
          }
  for (int b = 0; b < n; ++b) {
    for (int a = 0; a < 3; ++a) out.T[a][b] = mass[b] > 0 ? out.T[a][b] / mass[b] : std::nan("");
    out.coordination[b] = number[b] > 0 ? contacts[b] / number[b] : std::nan("");
  }
  return out;
}
}  // namespace

// Granular temperature and coordination of a pile while it settles (fast grains, contacts
// opening and closing), over a window of two samples, against brute_force_profiles: with
// bins and with the Gaussian kernel.
TYPED_TEST(Profiles, TemperatureAndCoordinationMatchBruteForce) {
  const Scene scene = resting_pile_scene();
  const InitialState initial = build_initial_state<TypeParam>(scene);
  Simulation<TypeParam> sim(scene, initial.particles);
  sim.run(6000);
  ProfileGridShape box_bins = bins(initial.base.top - 1.0, 0.5, 14);
  ProfileGridShape smooth = box_bins;
  smooth.gaussian = true;
  smooth.width = 0.4;
  const double area = 36.0;
  ProfileSampler<TypeParam> binned(sampling(false), box_bins, area), gauss(sampling(false), smooth, area);
  binned.start(0.0);
  gauss.start(0.0);
  std::vector<HostParticles> samples;
  for (int k = 0; k < 2; ++k) {
    if (k > 0) sim.run(300);
    binned.sample(sim.state());
    gauss.sample(sim.state());
    samples.push_back(sim.to_host());
  }
  for (const ProfileGridShape* g : {&box_bins, &smooth}) {
    const ProfileWindow w = (g->gaussian ? gauss : binned).finish_window(1.0, 0.0, 3);
    const BruteForceProfiles ref = brute_force_profiles(samples, *g);
    const char* kind = g->gaussian ? "gaussian" : "bins";
    double hottest = 0, most_contacts = 0;
    for (int b = 0; b < g->n_bins; ++b) {
      const std::vector<double>* T[3] = {&w.T_x, &w.T_y, &w.T_z};
      for (int a = 0; a < 3; ++a) {
        if (std::isnan(ref.T[a][b])) {
          EXPECT_TRUE(std::isnan((*T[a])[b])) << kind << " bin " << b << ": empty";
          continue;
        }
        EXPECT_NEAR((*T[a])[b], ref.T[a][b], 1e-9 * ref.T[a][b] + 1e-14) << kind << " bin " << b << ", T_" << a;
        hottest = std::max(hottest, ref.T[a][b]);
      }
      if (std::isnan(ref.coordination[b])) continue;
      EXPECT_NEAR(w.coordination[b], ref.coordination[b], 1e-9 * ref.coordination[b]) << kind << " bin " << b;
      EXPECT_NEAR(w.T[b], (ref.T[0][b] + ref.T[1][b] + ref.T[2][b]) / 3.0, 1e-9 * ref.T[0][b] + 1e-14) << kind;
      most_contacts = std::max(most_contacts, ref.coordination[b]);
    }
    EXPECT_GT(hottest, 1e-4) << kind << ": the grains move";
    EXPECT_GT(most_contacts, 1.5) << kind << ": the grains touch";
  }
}

namespace {
// A run of 2N steps against N steps, a checkpoint and N more, in precision P (its fields stored as
// P keeps them, written to the checkpoint as doubles and read back exactly). Reference: the
// uninterrupted run, bit for bit.
template <class ExecSpace, Precision P>
void expect_restart_bit_identical() {
  SCOPED_TRACE(precision_name(P));
  Scene scene = resting_pile_scene();
  scene.contact.kn = 2e5;
  scene.contact.gamma_n = 50;
  scene.run.dt = 1e-4;
  scene.run.skin = 0.1;
  scene.theta_degrees = 26;
  scene.run.precision = P;
  const InitialState initial = build_initial_state<ExecSpace>(scene);
  const long n = 3000;
  Simulation<ExecSpace, P> straight(scene, initial.particles);
  straight.run(2 * n);
  Simulation<ExecSpace, P> first(scene, initial.particles);
  first.run(n);
  CheckpointWriter w;
  first.write_checkpoint(w);
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("bagnold-restart-" + std::string(ExecSpace::name()) + "-" + precision_name(P) + ".bin"))
                               .string();
  w.commit(path, Comm::self());
  Simulation<ExecSpace, P> resumed(scene, first.to_host());
  resumed.read_checkpoint(CheckpointReader(path));
  std::filesystem::remove(path);
  resumed.run(n);
  ASSERT_GT(straight.neighbor_builds(), 2);  // rebuilds (and history carry-over) happened after the restart
  const HostParticles a = straight.to_host(), b = resumed.to_host();
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a.gid[i], b.gid[i]);
    for (int d = 0; d < 3; ++d) {
      ASSERT_EQ(a.x[i][d], b.x[i][d]) << "grain " << a.gid[i];
      ASSERT_EQ(a.v[i][d], b.v[i][d]) << "grain " << a.gid[i];
      ASSERT_EQ(a.omega[i][d], b.omega[i][d]) << "grain " << a.gid[i];
    }
  }
  EXPECT_EQ(straight.step_count(), resumed.step_count());
  EXPECT_EQ(straight.time(), resumed.time());
  // and a run of 2N steps differs from one of N (the comparison can fail)
  const HostParticles c = first.to_host();
  bool moved = false;
  for (size_t i = 0; i < a.size(); ++i) moved |= a.x[i][0] != c.x[i][0];
  EXPECT_TRUE(moved);
}
}  // namespace

TYPED_TEST(Profiles, RestartIsBitIdentical) {
  expect_restart_bit_identical<TypeParam, Precision::Double>();
  if constexpr (kAllPrecisions) {
    expect_restart_bit_identical<TypeParam, Precision::Mixed>();
    expect_restart_bit_identical<TypeParam, Precision::Float>();
  }
}

// A checkpoint records its precision: a restart in another one is refused with a message naming
// the file and both precisions, while a warm start (a new run from that state) may change it.
TYPED_TEST(Profiles, RestartInAnotherPrecisionIsRefused) {
  if constexpr (!kAllPrecisions) GTEST_SKIP() << kPrecisionNotBuilt;
  Scene scene = resting_pile_scene();
  scene.run.dt = 1e-4;
  scene.run.precision = Precision::Float;
  const InitialState initial = build_initial_state<TypeParam>(scene);
  Simulation<TypeParam, Precision::Float> first(scene, initial.particles);
  first.run(20);
  CheckpointWriter w;
  first.write_checkpoint(w);
  const std::string path =
      (std::filesystem::temp_directory_path() / ("bagnold-precision-" + std::string(TypeParam::name()) + ".bin"))
          .string();
  w.commit(path, Comm::self());
  scene.run.precision = Precision::Double;
  Simulation<TypeParam, Precision::Double> resumed(scene, first.to_host());
  try {
    resumed.read_checkpoint(CheckpointReader(path));
    ADD_FAILURE() << "a float checkpoint restarted in double";
  } catch (const CheckpointError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path), std::string::npos) << what;
    EXPECT_NE(what.find("float precision"), std::string::npos) << what;
    EXPECT_NE(what.find("run.precision is double"), std::string::npos) << what;
  }
  Simulation<TypeParam, Precision::Double> warm(scene, initial.particles);  // (at rest)
  EXPECT_NO_THROW(warm.read_checkpoint(CheckpointReader(path), /*warm=*/true));
  std::filesystem::remove(path);
  const HostParticles a = first.to_host(), b = warm.to_host();
  ASSERT_EQ(a.size(), b.size());
  long moving = 0;  // the warm start took the checkpoint's velocities, float values held exactly in double
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a.v[i][2], b.v[i][2]) << "grain " << a.gid[i];
    moving += a.v[i][2] != 0.0;
  }
  EXPECT_GT(moving, 0);
}

}  // namespace bagnold::test
