#pragma once
// The communication plan of one rank, rebuilt with the neighbor list: migration of the grains
// that left this rank's block (their contact history goes with them, keyed by global ids), then
// the ghost swaps of kernels/Halo.hpp, then at every step the forward update of ghost positions,
// velocities and spins. The neighbor list is full (each pair in both rows), so forces need no
// reverse communication. Messages go through host buffers (create_mirror_view: the same memory
// on host backends); an MPI library that reads device memory would save those copies.
#include <algorithm>
#include <vector>

#include "kernels/ContactHistory.hpp"
#include "kernels/DomainGrid.hpp"
#include "kernels/Halo.hpp"
#include "kernels/SpatialSort.hpp"
#include "base/Comm.hpp"

namespace bagnold {

// What one rebuild's plan moved, for the communication-volume model (perf/scaling).
struct HaloCounts {
  long ghosts_local = 0;    // ghosts copied on this rank (periodic images of its own grains)
  long ghosts_remote = 0;   // ghosts received from other ranks
  long messages = 0;        // point-to-point messages per step
  long migrated = 0;        // grains that arrived at the last rebuild
  long migrated_total = 0;  // ... and at every rebuild so far
};

template <class ExecSpace>
class HaloExchange {
 public:
  using M = typename ExecSpace::memory_space;

  struct Swap {
    int to = -1, from = -1;  // ranks; this rank for a local copy, -1 for nobody
    int send_first = 0, n_send = 0;
    int recv_first = 0, n_recv = 0;
    Vec3 shift{0, 0, 0};
    bool local_rank = false;  // to and from are this rank: a local copy (periodic images)
    bool local() const { return local_rank; }
  };

  void set_grid(const DomainGrid& grid, const Comm& comm) { grid_ = grid, comm_ = comm; }
  const DomainGrid& grid() const { return grid_; }
  const HaloCounts& counts() const { return counts_; }

  // Owned grains outside this rank's block go to the block's owner, with their history rows
  // from `snap` (taken before the rebuild); arrivals join the owned range and the snapshot.
  template <Precision P>
  void migrate(const ExecSpace& space, Particles<M, P>& p, HistorySnapshot<M, P>& snap) {
    counts_.migrated = 0;
    if (comm_.size() == 1) return;
    const int me = comm_.rank();
    const int n = p.n_owned;
    if (static_cast<int>(dest_.extent(0)) < n) dest_ = Kokkos::View<int*, M>("Halo::dest", n + n / 8 + 16);
    const auto dest = dest_;
    const auto x = p.x;
    const DomainGrid g = grid_;
    int n_leave = 0;
    Kokkos::parallel_reduce(
        "Halo::destinations", Kokkos::RangePolicy<ExecSpace>(space, 0, n),
        KOKKOS_LAMBDA(const int i, int& leave) {
          dest(i) = g.owner(x(i, 0), x(i, 1));
          leave += dest(i) != me;
        },
        n_leave);
    // leavers grouped by destination rank (host: there are few)
    auto dest_h = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), dest_);
    auto offsets_h = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), snap.offsets);
    const int old_rows = snap.n_rows;  // 0 before the first list: no history yet
    auto row_length = [&](int i) { return i < old_rows ? offsets_h(i + 1) - offsets_h(i) : 0; };
    std::vector<std::vector<int>> leaving(comm_.size());
    std::vector<int> stay;
    stay.reserve(n - n_leave);
    for (int i = 0; i < n; ++i) (dest_h(i) == me ? stay : leaving[dest_h(i)]).push_back(i);
    std::vector<int> order;    // leavers, by destination
    std::vector<int> hist_at;  // each leaver's first history entry in the packed history
    int n_hist = 0;
    for (const auto& l : leaving)
      for (int i : l) order.push_back(i), hist_at.push_back(n_hist), n_hist += row_length(i);
    const int width = owned_record_width(p);
    auto order_d = to_device(order, index_);
    Kokkos::View<double*, M> records("Halo::leaving", static_cast<size_t>(order.size()) * width);
    pack_owned(space, p, order_d, static_cast<int>(order.size()), records, width);
    Kokkos::View<double*, M> history("Halo::leaving_history", 4 * static_cast<size_t>(n_hist));
    {
      auto at = to_device(hist_at, hist_at_);
      const auto old_offsets = snap.offsets;
      const auto old_gid = snap.partner_gid;
      const auto old_shear = snap.shear;
      Kokkos::parallel_for(
          "Halo::pack_history", Kokkos::RangePolicy<ExecSpace>(space, 0, static_cast<int>(order.size())),
          KOKKOS_LAMBDA(const int k) {
            const int i = order_d(k);
            if (i >= old_rows) return;
            for (int s = old_offsets(i); s < old_offsets(i + 1); ++s) {
              const size_t e = 4 * static_cast<size_t>(at(k) + s - old_offsets(i));
              history(e) = static_cast<double>(old_gid(s));
              for (int d = 0; d < 3; ++d) history(e + 1 + d) = old_shear(s, d);
            }
          });
    }
    auto records_h = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), records);
    auto history_h = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), history);
    // one message per destination: count, records, history lengths, history entries
    std::vector<std::vector<char>> out(comm_.size());
    size_t k = 0;
    for (int r = 0; r < comm_.size(); ++r) {
      const long count = static_cast<long>(leaving[r].size());
      append_bytes(out[r], &count, 1);
      append_bytes(out[r], records_h.data() + k * width, count * width);
      std::vector<int> lengths;
      size_t entries = 0;
      for (long j = 0; j < count; ++j) {
        const int i = order[k + j];
        lengths.push_back(row_length(i));
        entries += lengths.back();
      }
      append_bytes(out[r], lengths.data(), lengths.size());
      if (count > 0) append_bytes(out[r], history_h.data() + 4 * static_cast<size_t>(hist_at[k]), 4 * entries);
      k += count;
    }
    const std::vector<std::vector<char>> in = comm_.all_to_all(out);
    // unpack: arrivals' records and history rows, concatenated over the senders
    std::vector<double> arrived, arrived_history;
    std::vector<int> arrived_lengths;
    for (const std::vector<char>& msg : in) {
      const char* c = msg.data();
      long count = 0;
      std::memcpy(&count, c, sizeof count);
      c += sizeof count;
      const double* rec = reinterpret_cast<const double*>(c);
      arrived.insert(arrived.end(), rec, rec + count * width);
      c += count * width * sizeof(double);
      const int* len = reinterpret_cast<const int*>(c);
      size_t entries = 0;
      for (long j = 0; j < count; ++j) arrived_lengths.push_back(len[j]), entries += len[j];
      c += count * sizeof(int);
      const double* h = reinterpret_cast<const double*>(c);
      arrived_history.insert(arrived_history.end(), h, h + 4 * entries);
    }
    const int n_arrive = static_cast<int>(arrived_lengths.size());
    const int n_stay = static_cast<int>(stay.size());
    // owned range: the ones that stay, in their order, then the arrivals
    auto stay_d = to_device(stay, dest_);  // (dest_ is read already: its room holds the stayers)
    p.for_each_reordered_field([&](const char*, auto& view) { detail::gather_in_order(space, view, stay_d, n_stay); });
    const int n_new = n_stay + n_arrive;
    p.reserve(n_new);
    p.reserve_owned_only(n_new);
    if (p.has_gear_derivatives()) p.reserve_gear_derivatives(n_new);
    p.n_owned = n_new;
    p.n_ghost = 0;
    if (n_arrive > 0) {
      Kokkos::View<double*, M> rec_d("Halo::arrived", arrived.size());
      copy_to(rec_d, arrived);
      unpack_owned(space, p, n_stay, n_arrive, rec_d, width);
      append_history(space, p, n_stay, arrived_lengths, arrived_history, snap);
    }
    counts_.migrated = n_arrive;
    counts_.migrated_total += n_arrive;
    space.fence();
  }

  // The ghost plan for the current owned positions (every swap, in order), and the ghosts'
  // static values and first positions.
  template <Precision P>
  void build(const ExecSpace& space, Particles<M, P>& p, double cut) {
    swaps_.clear();
    p.n_ghost = 0;
    int at = 0;
    counts_.ghosts_local = counts_.ghosts_remote = counts_.messages = 0;
    const int me = comm_.rank();
    for (int d = 0; d < 3; ++d) {
      if (grid_.ranks[d] == 1 && !grid_.box.periodic[d]) continue;
      const int n_candidates = p.n_local();  // owned and the ghosts of earlier directions
      for (int side : {-1, +1}) {
        Swap s;
        s.to = grid_.neighbor(d, side);
        s.from = grid_.neighbor(d, -side);
        s.local_rank = s.to == me && s.from == me;
        if (s.to < 0 && s.from < 0) continue;
        const double length = grid_.box.length(d);
        // crossing the periodic boundary: the image sits one box length beyond the far face
        double image = 0;
        if (side < 0 && grid_.coord[d] == 0) image = length;
        if (side > 0 && grid_.coord[d] == grid_.ranks[d] - 1) image = -length;
        (d == 0 ? s.shift.x : d == 1 ? s.shift.y : s.shift.z) = image;
        s.send_first = at;
        if (s.to >= 0) {
          const double threshold = side < 0 ? grid_.lo(d) + cut : grid_.hi(d) - cut;
          s.n_send = select_for_swap(space, p, n_candidates, d, side, threshold, index_plan_, at);
        }
        at += s.n_send;
        s.recv_first = p.n_local();
        if (s.local()) {
          s.n_recv = s.n_send;
          p.reserve(s.recv_first + s.n_recv);
          copy_swap(space, p, index_plan_, s.send_first, s.n_send, s.recv_first, s.shift, true);
          counts_.ghosts_local += s.n_recv;
        } else {
          long n_send = s.n_send, n_recv = 0;
          std::vector<char> a, b;
          append_bytes(a, &n_send, 1);
          comm_.exchange(s.to, a, s.from, b, 100 + static_cast<int>(swaps_.size()));
          if (s.from >= 0) std::memcpy(&n_recv, b.data(), sizeof n_recv);
          s.n_recv = static_cast<int>(n_recv);
          p.reserve(s.recv_first + s.n_recv);
          send_and_receive(space, p, s, static_cast<int>(swaps_.size()), true);
          counts_.ghosts_remote += s.n_recv;
          counts_.messages += (s.to >= 0) + (s.from >= 0);
        }
        p.n_ghost += s.n_recv;
        swaps_.push_back(s);
      }
    }
    space.fence();
  }

  // Positions, velocities and spins of every ghost from its source, swap by swap.
  template <Precision P>
  void update(const ExecSpace& space, Particles<M, P>& p) {
    for (size_t k = 0; k < swaps_.size(); ++k) {
      const Swap& s = swaps_[k];
      if (s.local())
        copy_swap(space, p, index_plan_, s.send_first, s.n_send, s.recv_first, s.shift, false);
      else
        send_and_receive(space, p, s, static_cast<int>(k), false);
    }
  }

  // The arrivals' rows become rows n_rows.. of the snapshot, found through their gids. (Public
  // only because nvcc's device lambdas may not sit in private member functions.)
  template <Precision P>
  void append_history(const ExecSpace& space, const Particles<M, P>& p, int first, const std::vector<int>& lengths,
                      const std::vector<double>& entries, HistorySnapshot<M, P>& snap) {
    auto offsets_h = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), snap.offsets);
    const int old_rows = snap.n_rows;
    const int old_slots = old_rows > 0 ? offsets_h(old_rows) : 0;
    const int n_arrive = static_cast<int>(lengths.size());
    Kokkos::View<int*, M> offsets("HistorySnapshot::offsets", old_rows + n_arrive + 1);
    auto new_h = Kokkos::create_mirror_view(offsets);
    new_h(0) = 0;
    for (int i = 1; i <= old_rows; ++i) new_h(i) = offsets_h(i);
    for (int k = 0; k < n_arrive; ++k) new_h(old_rows + k + 1) = new_h(old_rows + k) + lengths[k];
    Kokkos::deep_copy(offsets, new_h);
    const int slots = new_h(old_rows + n_arrive);
    Kokkos::resize(snap.partner_gid, slots);
    Kokkos::resize(snap.shear, slots);
    Kokkos::View<double*, M> e_d("Halo::arrived_history", entries.size());
    copy_to(e_d, entries);
    const auto partner_gid = snap.partner_gid;
    const auto shear = snap.shear;
    Kokkos::parallel_for(
        "Halo::unpack_history", Kokkos::RangePolicy<ExecSpace>(space, 0, slots - old_slots),
        KOKKOS_LAMBDA(const int e) {
          partner_gid(old_slots + e) = static_cast<GlobalId>(e_d(4 * e));
          for (int d = 0; d < 3; ++d) shear(old_slots + e, d) = e_d(4 * e + 1 + d);
        });
    const auto history_row = p.history_row;
    Kokkos::parallel_for(
        "Halo::arrived_rows", Kokkos::RangePolicy<ExecSpace>(space, 0, n_arrive),
        KOKKOS_LAMBDA(const int k) { history_row(first + k) = old_rows + k; });
    snap.offsets = offsets;
    snap.n_rows = old_rows + n_arrive;
  }

 private:
  template <Precision P>
  void send_and_receive(const ExecSpace& space, Particles<M, P>& p, const Swap& s, int tag, bool with_static) {
    const int stride = kGhostMoving + (with_static ? kGhostStatic : 0);
    grow(send_, send_h_, static_cast<size_t>(s.n_send) * stride);
    grow(recv_, recv_h_, static_cast<size_t>(s.n_recv) * stride);
    pack_swap(space, p, index_plan_, s.send_first, s.n_send, s.shift, with_static, send_);
    space.fence();
    Kokkos::deep_copy(send_h_, send_);  // nothing to copy on a host backend: the mirror is the view
    comm_.exchange(s.to, send_h_.data(), static_cast<size_t>(s.n_send) * stride, s.from, recv_h_.data(),
                   static_cast<size_t>(s.n_recv) * stride, tag);
    Kokkos::deep_copy(recv_, recv_h_);
    unpack_swap(space, p, s.recv_first, s.n_recv, with_static, recv_);
  }

  using HostBuffer = typename Kokkos::View<double*, M>::HostMirror;
  static void grow(Kokkos::View<double*, M>& v, HostBuffer& h, size_t n) {
    if (v.extent(0) >= n && h.extent(0) == v.extent(0)) return;
    if (v.extent(0) < n) v = Kokkos::View<double*, M>("Halo::buffer", n + n / 4 + 64);
    h = Kokkos::create_mirror_view(v);
  }
  static Kokkos::View<int*, M> to_device(const std::vector<int>& values, Kokkos::View<int*, M>& keep) {
    if (keep.extent(0) < values.size())
      keep = Kokkos::View<int*, M>("Halo::index", values.size() + values.size() / 4 + 16);
    auto h = Kokkos::create_mirror_view(keep);
    std::copy(values.begin(), values.end(), h.data());
    Kokkos::deep_copy(keep, h);
    return keep;
  }
  static void copy_to(const Kokkos::View<double*, M>& d, const std::vector<double>& values) {
    Kokkos::View<const double*, Kokkos::HostSpace, Kokkos::MemoryTraits<Kokkos::Unmanaged>> h(values.data(),
                                                                                              values.size());
    Kokkos::deep_copy(d, h);
  }

  DomainGrid grid_;
  Comm comm_ = Comm::self();
  std::vector<Swap> swaps_;
  Kokkos::View<int*, M> index_plan_;  // every swap's send list, concatenated
  Kokkos::View<int*, M> dest_, index_, hist_at_;
  Kokkos::View<double*, M> send_, recv_;
  HostBuffer send_h_, recv_h_;
  HaloCounts counts_;
};

}  // namespace bagnold
