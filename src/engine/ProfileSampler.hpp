#pragma once
// Drives the profile kernels of one run: accumulates samples on the device, hands out the stress
// sink for sampling steps, and turns the sums into a ProfileWindow when a window is full.
#include "kernels/ContactSink.hpp"
#include "engine/CheckpointViews.hpp"
#include "base/Comm.hpp"
#include "io/ProfileWindow.hpp"
#include "engine/SimulationState.hpp"

namespace bagnold {

template <class ExecSpace>
class ProfileSampler {
 public:
  using memory_space = typename ExecSpace::memory_space;

  // budget: the scene books the energy budget (run.energy_budget): dissipation profiles too
  ProfileSampler(const ProfileSettings& settings, const ProfileGridShape& shape, double area, bool budget = false)
      : settings_(settings), grid_(shape), area_(area), sums_("Profiles::sums", shape.n_bins, field::Count) {
    if (budget) dissipation_ = DissipationSums<memory_space>("Profiles::dissipation", shape.n_bins);
    sink_.stress = true;
    sink_.grid = grid_;
    sink_.sums = sums_;
  }

  const ProfileGridShape& grid() const { return grid_; }
  bool started() const { return started_; }
  void start(double time) {
    started_ = true;
    window_start_ = time;
  }
  bool due(long step) const { return started_ && step % settings_.sample_every == 0; }
  // For the force phase of a sampling step: null when the scene does not ask for stress.
  const ContactSink<memory_space>* stress_sink() const { return settings_.stress ? &sink_ : nullptr; }

  template <Precision P>
  void sample(const SimulationState<ExecSpace, P>& s) {
    sample_grain_fields(s.space, s.particles, s.list, grid_, s.flat_wall, s.wall_z, sums_);
    if (dissipation_.extent(0) > 0 && s.budget_work.extent(0) > 0)
      sample_dissipation(s.space, s.particles, s.budget_work, s.dt, grid_, dissipation_);
    ++samples_;
  }
  bool window_full(double time, double dt) const {
    return samples_ > 0 && time >= window_start_ + settings_.window - 0.5 * dt;
  }
  // Collective: the bin sums of every rank add up (MPI_Allreduce) before the window is made.
  ProfileWindow finish_window(double time, double theta, int dimension, const Comm& comm = Comm::self()) {
    std::vector<double> sums = global_sums(comm);
    ProfileWindow w = bagnold::finish_window(sums, grid_, area_, samples_, settings_.stress, dimension);
    if (dissipation_.extent(0) > 0) add_dissipation(w, global_dissipation(comm), grid_, area_, samples_);
    w.t_start = window_start_;
    w.t_end = time;
    w.theta = theta;
    Kokkos::deep_copy(sums_, 0.0);
    if (dissipation_.extent(0) > 0) Kokkos::deep_copy(dissipation_, 0.0);
    samples_ = 0;
    window_start_ = time;
    return w;
  }

  // Collective; the checkpoint holds the sum over ranks, and only the root takes it back.
  void save(CheckpointWriter& w, const Comm& comm = Comm::self()) const {
    w.put("profiles.sums", global_sums(comm));
    if (dissipation_.extent(0) > 0) w.put("profiles.dissipation", global_dissipation(comm));
    w.put_value("profiles.samples", samples_);
    w.put_value("profiles.window_start", window_start_);
    w.put_value("profiles.started", started_);
  }
  void load(const CheckpointReader& r, const Comm& comm = Comm::self()) {
    if (r.get<double>("profiles.sums").size() != sums_.size())
      throw CheckpointError(r.path() + ": its profile bins differ from the scene's");
    Kokkos::View<double*, memory_space> f = flat();
    if (comm.is_root())
      get_view(r, "profiles.sums", f);
    else
      Kokkos::deep_copy(f, 0.0);
    if (dissipation_.extent(0) > 0) {
      Kokkos::View<double*, memory_space> d(dissipation_.data(), dissipation_.size());
      if (comm.is_root())
        get_view(r, "profiles.dissipation", d);
      else
        Kokkos::deep_copy(d, 0.0);
    }
    samples_ = r.get_value<long>("profiles.samples");
    window_start_ = r.get_value<double>("profiles.window_start");
    started_ = r.get_value<bool>("profiles.started");
  }

 private:
  // A view's values (row-major), summed over ranks.
  template <class View>
  static std::vector<double> summed_over_ranks(const View& view, const Comm& comm) {
    auto h = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), view);
    std::vector<double> sums(h.data(), h.data() + h.size());
    comm.sum_in_place(sums.data(), sums.size());
    return sums;
  }
  std::vector<double> global_sums(const Comm& comm) const { return summed_over_ranks(sums_, comm); }
  std::vector<double> global_dissipation(const Comm& comm) const { return summed_over_ranks(dissipation_, comm); }
  Kokkos::View<double*, memory_space> flat() const {  // the sums as one row-major vector
    return Kokkos::View<double*, memory_space>(sums_.data(), sums_.size());
  }
  ProfileSettings settings_;
  ProfileGrid grid_;
  double area_ = 1;
  ProfileSums<memory_space> sums_;
  DissipationSums<memory_space> dissipation_;  // run.energy_budget only
  ContactSink<memory_space> sink_;
  long samples_ = 0;
  double window_start_ = 0;
  bool started_ = false;
};

}  // namespace bagnold
