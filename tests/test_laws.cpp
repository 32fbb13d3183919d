// Contact laws in isolation (reference: energy conservation of the elastic part, by finite
// differences). For a frictionless, undamped pair the normal force must be -dU/dr with
// U = k_n delta^2 / 2 (Model L) and U = (2/5) (k_n / sqrt(d_eff)) delta^(5/2) (Model H), for
// equal and unequal spheres; and the force must act along the line of centres, opposite on the two.
// The law on packs of contacts (the host's contact loop) against the same law one contact at a
// time (reference: the scalar law, to rounding). The contact test of the host's half-list loop on
// four slots at once against the scalar test slot by slot (reference: the scalar test, exactly).
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "kernels/ContactForces.hpp"

namespace bagnold::test {

namespace {

using Frictionless = Effects<3, false, false, false, LeverArm::Radius, HistoryUpdate::Lammps, true>;

template <class Law>
Vec3 force_on_i(const Law& law, Vec3 del, double ri, double rj) {
  Vec3 u{0, 0, 0}, f{0, 0, 0}, t{0, 0, 0}, t_j{0, 0, 0};
  contact_force<Frictionless>(law, del, norm2(del), ri, rj, 4.0 * ri * rj / (ri + rj), Vec3{0, 0, 0}, Vec3{0, 0, 0},
                              Vec3{0, 0, 0}, 1.0, 1e-4, true, u, f, t, t_j);
  return f;
}

double energy(bool hertz, double kn, double delta, double d_eff) {
  return hertz ? 0.4 * kn / std::sqrt(d_eff) * std::pow(delta, 2.5) : 0.5 * kn * delta * delta;
}

template <class Law>
void check_law(bool hertz) {
  const double kn = 2e5;
  const Law law{SpringDashpotParameters{kn, 0.0, 0.0, 0.0, 0.0}};
  for (const auto& [ri, rj] : {std::pair{0.5, 0.5}, std::pair{0.5, 1.0}, std::pair{0.3, 0.8}}) {
    const double d_eff = 4 * ri * rj / (ri + rj);
    for (double delta : {1e-4, 1e-3, 1e-2}) {
      const double r = ri + rj - delta;
      const Vec3 dir{0.6, -0.48, 0.64};  // unit vector
      const Vec3 f = force_on_i(law, r * dir, ri, rj);
      const double h = 1e-3 * delta;
      const double dU_dr = (energy(hertz, kn, delta - h, d_eff) - energy(hertz, kn, delta + h, d_eff)) / (2 * h);
      EXPECT_NEAR(dot(f, dir), -dU_dr, 1e-6 * std::abs(dU_dr)) << "R=" << ri << "," << rj << " delta=" << delta;
      EXPECT_NEAR(norm2(f - dot(f, dir) * dir), 0.0, 1e-20 * norm2(f)) << "force off the line of centres";
      const Vec3 g = force_on_i(law, -r * dir, rj, ri);
      EXPECT_NEAR(norm2(f + g), 0.0, 1e-24 * norm2(f)) << "Newton's third law";
    }
  }
}

// The host's contact loop runs the law on packs of lanes_of<R> contacts at once (kernels/Pack.hpp).
// Reference: the same law one contact at a time. Each lane must agree to rounding (the compiler
// may fuse a multiply and an add in one form and not in the other), with sticking and sliding
// contacts, frozen-like (m_eff = m_i) and moving partners, all mixed in every pack.
template <class Fx, class Law>
void check_packs_against_single_contacts(const Law& law, double tolerance) {
  using R = typename Fx::Real;
  using P = Lanes<R>;
  constexpr int W = lanes_of<R>;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const double force_scale = law.p.kn * 1e-2, torque_scale = force_scale, u_scale = 1e-2;
  int sliding = 0, sticking = 0;
  for (int trial = 0; trial < 40; ++trial) {
    Vec3T<R> del[W], vij[W], wi[W], wj[W], u[W];
    R ri[W], rj[W], meff[W];
    Vec3T<P> del_p, vij_p, wi_p, wj_p, u_p;
    P ri_p, rj_p, meff_p;
    for (int b = 0; b < W; ++b) {
      Vec3 dir{unit(rng), unit(rng), unit(rng)};
      dir = (1.0 / std::sqrt(norm2(dir))) * dir;
      ri[b] = R(0.5 + 0.1 * unit(rng));
      rj[b] = R(0.5 + 0.1 * unit(rng));
      const double overlap = 5e-3 * (1.0 + unit(rng)) + 1e-5;
      del[b] = convert<R>((double(ri[b]) + double(rj[b]) - overlap) * dir);
      vij[b] = convert<R>(Vec3{unit(rng), unit(rng), unit(rng)});
      wi[b] = convert<R>(Vec3{unit(rng), unit(rng), unit(rng)});
      wj[b] = convert<R>(Vec3{unit(rng), unit(rng), unit(rng)});
      // a tangential u_t of up to 4e-3: k_t |u| from 0 to about 2.3 mu |F_n| at the mean overlap
      const Vec3 raw{unit(rng), unit(rng), unit(rng)};
      u[b] = convert<R>(4e-3 * (raw - dot(raw, dir) * dir));
      meff[b] = R(b % 3 == 0 ? 0.52 : 0.26);
      set_lane(del_p, b, del[b]);
      set_lane(vij_p, b, vij[b]);
      set_lane(wi_p, b, wi[b]);
      set_lane(wj_p, b, wj[b]);
      set_lane(u_p, b, u[b]);
      set_lane(ri_p, b, ri[b]);
      set_lane(rj_p, b, rj[b]);
      set_lane(meff_p, b, meff[b]);
    }
    Vec3T<P> f_p, t_p, tj_p;
    contact_force<Fx, true>(law, del_p, norm2(del_p), ri_p, rj_p, P(4) * ri_p * rj_p / (ri_p + rj_p), vij_p, wi_p, wj_p,
                            meff_p, P(R(1e-4)), true, u_p, f_p, t_p, tj_p);
    for (int b = 0; b < W; ++b) {
      Vec3T<R> f, t, tj;
      contact_force<Fx, true>(law, del[b], norm2(del[b]), ri[b], rj[b], R(4) * ri[b] * rj[b] / (ri[b] + rj[b]), vij[b],
                              wi[b], wj[b], meff[b], R(1e-4), true, u[b], f, t, tj);
      const Vec3 n = (1.0 / std::sqrt(double(norm2(del[b])))) * convert<double>(del[b]);
      const Vec3 ft = convert<double>(f) - dot(convert<double>(f), n) * n;
      const double fn = std::fabs(dot(convert<double>(f), n));
      (std::sqrt(norm2(ft)) > (1.0 - 1e-4) * law.p.mu * fn ? sliding : sticking) += 1;
      auto near = [&](Vec3T<R> a, Vec3T<R> e, double scale, const char* what) {
        EXPECT_NEAR(double(a.x), double(e.x), tolerance * scale) << what << ", lane " << b << ", trial " << trial;
        EXPECT_NEAR(double(a.y), double(e.y), tolerance * scale) << what << ", lane " << b << ", trial " << trial;
        EXPECT_NEAR(double(a.z), double(e.z), tolerance * scale) << what << ", lane " << b << ", trial " << trial;
      };
      near(lane(f_p, b), f, force_scale, "force");
      near(lane(t_p, b), t, torque_scale, "torque on i");
      near(lane(tj_p, b), tj, torque_scale, "torque on j");
      near(lane(u_p, b), u[b], u_scale, "u_t");
    }
  }
  EXPECT_GT(sliding, 20) << "sliding contacts (capped at mu |F_n|) must be among the lanes";
  EXPECT_GT(sticking, 20) << "sticking contacts must be among the lanes";
}

}  // namespace

TEST(ContactLaws, ModelLIsMinusGradientOfHarmonicEnergy) { check_law<LinearSpringDashpot>(false); }
TEST(ContactLaws, ModelHIsMinusGradientOfHertzEnergy) { check_law<HertzSpringDashpot>(true); }

TEST(ContactLaws, PackedContactsMatchSingleContacts) {
  const SpringDashpotParameters p{2e5, 50.0, 2e5 * 2.0 / 7.0, 0.0, 0.5};
  const SpringDashpotParameters damped{2e5, 50.0, 2e5 * 2.0 / 7.0, 25.0, 0.5};
  check_packs_against_single_contacts<Effects<3, true, true, false, LeverArm::Radius, HistoryUpdate::Lammps, true>>(
      LinearSpringDashpot{p}, 1e-12);
  check_packs_against_single_contacts<
      Effects<3, true, true, true, LeverArm::HalfDistance, HistoryUpdate::Paper, false>>(HertzSpringDashpot{damped},
                                                                                         1e-12);
  // In float the overlap R_i + R_j - r is a difference of numbers of order 1: its rounding, about
  // 6e-8 d, gives forces that differ by k_n 6e-8 ~ 0.01 (5e-6 of the force scale) between any two
  // evaluation orders, and the same holds of float against double here.
  check_packs_against_single_contacts<
      Effects<3, true, true, true, LeverArm::HalfDistance, HistoryUpdate::Paper, true, Precision::Float>>(
      LinearSpringDashpot{damped}, 1e-4);
}

// Pass 1 of the half-list loop on packs (ContactForces.hpp, AVX2 hosts): for every slot the same
// decision as the scalar test !(|x_i - x_j|^2 >= (R_i + R_j)^2), the contacts and the just opened
// slots listed in slot order, the touching flags rewritten; pairs exactly at touching distance,
// positions holding a NaN, pairs that another rounding order of |d|^2 would decide the other way,
// and a slot count that leaves a tail for the scalar loop.
TEST(ContactLaws, PackedContactTestsMatchScalarTests) {
#if BAGNOLD_AVX2_ROWS
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> coordinate(0.0, 2.5), radius_of(0.3, 0.7);
  const int n_grains = 60;
  std::vector<double> x(3 * n_grains), radius(n_grains);
  for (int g = 0; g < n_grains; ++g) {
    for (int c = 0; c < 3; ++c) x[3 * g + c] = coordinate(rng);
    radius[g] = radius_of(rng);
  }
  // grains 1 and 2 exactly touching (distances and radii exact in binary), 3 and 4 one ulp closer
  // than that, 5 at NaN
  x[3 * 1 + 0] = 1.0, x[3 * 1 + 1] = 1.0, x[3 * 1 + 2] = 1.0, radius[1] = 0.5;
  x[3 * 2 + 0] = 1.0, x[3 * 2 + 1] = 1.0, x[3 * 2 + 2] = 2.0, radius[2] = 0.5;
  x[3 * 3 + 0] = 0.5, x[3 * 3 + 1] = 0.5, x[3 * 3 + 2] = 0.5, radius[3] = 0.5;
  x[3 * 4 + 0] = 0.5, x[3 * 4 + 1] = 0.5, x[3 * 4 + 2] = std::nextafter(1.5, 0.0), radius[4] = 0.5;
  x[3 * 5 + 1] = std::nan("");
  // grains 6 to 9: two pairs whose decision depends on the rounding order of |d|^2, each at a
  // distance where squared_distance's order (the scalar test's) and another order fall on
  // either side of (R_i + R_j)^2 (found by search below): the unfused x^2 + y^2 + z^2, and
  // the multiply-adds in the other order
  auto unfused = [](double a, double b, double c) {
    volatile double a2 = a * a, b2 = b * b, c2 = c * c;  // (volatile: no multiply-add)
    volatile double ab = a2 + b2;
    return ab + c2;
  };
  auto swapped = [](double a, double b, double c) { return std::fma(a, a, std::fma(c, c, b * b)); };
  std::uniform_real_distribution<double> direction(-1.0, 1.0);
  auto place_straddling_pair = [&](int g, auto other_order) {
    for (int attempt = 0; attempt < 100000; ++attempt) {
      double u0 = direction(rng), u1 = direction(rng), u2 = direction(rng);
      const double len = std::sqrt(u0 * u0 + u1 * u1 + u2 * u2);
      if (len < 0.3) continue;
      const double radsum = 0.9 + 0.2 * coordinate(rng) / 2.5;
      u0 *= radsum / len, u1 *= radsum / len, u2 *= radsum / len;
      const double cut = radsum * radsum;
      const bool ours = !(squared_distance(u0, u1, u2) >= cut), theirs = !(other_order(u0, u1, u2) >= cut);
      if (ours == theirs) continue;
      // grain g + 1 at the origin, so that x_g - x_{g+1} is d exactly; R = radsum / 2 each, exactly
      x[3 * g] = u0, x[3 * g + 1] = u1, x[3 * g + 2] = u2, radius[g] = radsum / 2;
      x[3 * g + 3] = 0.0, x[3 * g + 4] = 0.0, x[3 * g + 5] = 0.0, radius[g + 1] = radsum / 2;
      return ours;
    }
    ADD_FAILURE() << "no pair found whose decision depends on the rounding order";
    return false;
  };
  const bool contact_6 = place_straddling_pair(6, unfused), contact_8 = place_straddling_pair(8, swapped);
  const int n = 203;  // slots: rows of 1 to 6 slots, as in a group of the loop
  std::vector<int> partners(n), row_of(n);
  std::vector<std::uint8_t> touching(n);
  for (int k = 0, i = 0; k < n; ++i)
    for (int m = 0, len = 1 + i % 6; m < len && k < n; ++m, ++k) row_of[k] = i % n_grains;
  std::uniform_int_distribution<int> grain(0, n_grains - 1), flag(0, 1);
  for (int k = 0; k < n; ++k) {
    partners[k] = grain(rng);
    touching[k] = std::uint8_t(flag(rng));
  }
  for (const auto& [k, i, j] : {std::array{4, 1, 2}, std::array{9, 2, 1}, std::array{13, 3, 4}, std::array{17, 5, 0},
                                std::array{18, 0, 5}, std::array{21, 6, 7}, std::array{26, 8, 9}})
    row_of[k] = i, partners[k] = j;
  const int s0 = 1000;  // the group's first slot in the list: opened slots are counted from the list's start

  std::vector<int> contact(n, -1), opened(n, -1);
  std::vector<std::uint8_t> packed_touching = touching;
  int n_contacts = 0, n_opened = 0;
  const int done = detail::contact_tests_in_lanes<true>(x.data(), radius.data(), partners.data(), row_of.data(),
                                                        packed_touching.data(), s0, n, contact.data(), n_contacts,
                                                        opened.data(), n_opened);
  EXPECT_EQ(done, n - n % 4);

  std::vector<int> expect_contact, expect_opened;
  for (int k = 0; k < done; ++k) {
    const int i = row_of[k], j = partners[k];
    const double d0 = x[3 * i] - x[3 * j], d1 = x[3 * i + 1] - x[3 * j + 1], d2 = x[3 * i + 2] - x[3 * j + 2];
    const double radsum = radius[i] + radius[j];
    const bool in_contact = !(squared_distance(d0, d1, d2) >= radsum * radsum);
    if (in_contact) expect_contact.push_back(k);
    if (touching[k] == 1 && !in_contact) expect_opened.push_back(s0 + k);
    EXPECT_EQ(int(packed_touching[k]), int(in_contact)) << "slot " << k;
  }
  for (int k = done; k < n; ++k) EXPECT_EQ(packed_touching[k], touching[k]) << "slot " << k << " is the tail's";
  ASSERT_EQ(n_contacts, int(expect_contact.size()));
  ASSERT_EQ(n_opened, int(expect_opened.size()));
  for (int m = 0; m < n_contacts; ++m) EXPECT_EQ(contact[m], expect_contact[m]);
  for (int m = 0; m < n_opened; ++m) EXPECT_EQ(opened[m], expect_opened[m]);
  // the special pairs: exact touching is no contact, one ulp closer is, a NaN counts as one
  EXPECT_EQ(packed_touching[4], 0);
  EXPECT_EQ(packed_touching[9], 0);
  EXPECT_EQ(packed_touching[13], 1);
  EXPECT_EQ(packed_touching[17], 1);
  EXPECT_EQ(packed_touching[18], 1);
  // the pairs that another rounding order would decide the other way
  EXPECT_EQ(packed_touching[21], int(contact_6));
  EXPECT_EQ(packed_touching[26], int(contact_8));
  EXPECT_GT(n_contacts, 5);  // the random pairs hold contacts, open ones and just opened ones
  EXPECT_GT(done - n_contacts, 5);
  EXPECT_GT(n_opened, 0);
#else
  GTEST_SKIP() << "this host build has no packed contact test (AVX2 and FMA)";
#endif
}

}  // namespace bagnold::test
