#pragma once
// A checkpoint's grain rows as one rank holds them: at start-up its slice of the file (each rank
// reads about 1/P of the rows), then, once the Simulation has handed every grain to the rank of
// its block, the rows of that rank's own grains. Host-only.
#include <cstring>
#include <string>
#include <vector>

#include "base/Comm.hpp"
#include "io/Checkpoint.hpp"
#include "scene/InitialState.hpp"

namespace bagnold {

struct CheckpointRows {
  std::vector<GlobalId> gid;
  std::vector<std::string> names;            // the per-grain records, "grain." left off
  std::vector<int> widths;                   // values per row of each
  std::vector<std::vector<double>> columns;  // each: rows x width
  std::vector<int> history_lengths;          // contact-history entries of each row
  std::vector<double> history;               // each entry: partner gid, then u_t (4 values)

  size_t size() const { return gid.size(); }
  const std::vector<double>& column(const std::string& name, const std::string& path) const {
    for (size_t c = 0; c < names.size(); ++c)
      if (names[c] == name) return columns[c];
    throw CheckpointError(path + ": no record 'grain." + name + "' (written by another version?)");
  }
  int width(const std::string& name) const {
    for (size_t c = 0; c < names.size(); ++c)
      if (names[c] == name) return widths[c];
    return 0;
  }

  // Rows [first, first + count) of the file, with their history.
  static CheckpointRows read(const CheckpointReader& r, size_t first, size_t count, size_t history_first) {
    CheckpointRows rows;
    const size_t n = r.bytes("grain.gid_order") / sizeof(GlobalId);
    rows.gid = r.get_rows<GlobalId>("grain.gid_order", 1, first, count);
    for (const std::string& name : r.names()) {
      if (name.rfind("grain.", 0) != 0 || name == "grain.gid_order") continue;
      const size_t values = r.bytes(name) / sizeof(double);
      if (n == 0) continue;  // (no grains: no rows to read)
      if (values % n != 0) throw CheckpointError(r.path() + ": record '" + name + "' has the wrong size");
      rows.names.push_back(name.substr(6));
      rows.widths.push_back(static_cast<int>(values / n));
      rows.columns.push_back(r.get_rows<double>(name, values / n, first, count));
    }
    rows.history_lengths = r.get_rows<int>("history.lengths", 1, first, count);
    size_t entries = 0;
    for (int k : rows.history_lengths) entries += static_cast<size_t>(k);
    rows.history = r.get_rows<double>("history.entries", 4, history_first, entries);
    return rows;
  }
  static CheckpointRows whole(const CheckpointReader& r) {
    return read(r, 0, r.bytes("grain.gid_order") / sizeof(GlobalId), 0);
  }
  // This rank's contiguous share of the rows (collective).
  // The sizes are checked on every rank alike, so that all of them refuse a damaged file together.
  static CheckpointRows slice(const CheckpointReader& r, const Comm& comm) {
    const size_t n = r.bytes("grain.gid_order") / sizeof(GlobalId);
    if (r.bytes("history.lengths") != n * sizeof(int))
      throw CheckpointError(r.path() + ": record 'history.lengths' has the wrong size");
    const size_t first = n * comm.rank() / comm.size(), last = n * (comm.rank() + 1) / comm.size();
    const auto lengths = r.get_rows<int>("history.lengths", 1, first, last - first);
    long entries = 0;
    bool negative = false;
    for (int k : lengths) entries += k < 0 ? 0 : k, negative = negative || k < 0;
    if (comm.any(negative)) throw CheckpointError(r.path() + ": record 'history.lengths' holds a negative length");
    if (r.bytes("history.entries") != static_cast<size_t>(comm.sum(entries)) * 4 * sizeof(double))
      throw CheckpointError(r.path() + ": record 'history.entries' has the wrong size");
    return read(r, first, last - first, static_cast<size_t>(comm.sum_below(entries)));
  }

  // The grains as they were at the last neighbor build (x = x_at_build).
  HostParticles particles(const Box& box, const std::string& path) const {
    HostParticles h;
    h.box = box;
    const auto &x = column("x_at_build", path), &v = column("v", path), &w = column("omega", path);
    const auto &radius = column("radius", path), &mass = column("mass", path), &type = column("type", path);
    const auto &frozen = column("frozen", path), &image = column("image", path);
    const size_t n = size();
    if (x.size() != 3 * n || v.size() != 3 * n || w.size() != 3 * n || radius.size() != n || mass.size() != n ||
        type.size() != n || frozen.size() != n || image.size() != 3 * n)
      throw CheckpointError(path + ": its grain records disagree in length");
    for (size_t i = 0; i < n; ++i) {
      h.add(gid[i], static_cast<int>(type[i]), radius[i], mass[i], {x[3 * i], x[3 * i + 1], x[3 * i + 2]});
      h.v.back() = {v[3 * i], v[3 * i + 1], v[3 * i + 2]};
      h.omega.back() = {w[3 * i], w[3 * i + 1], w[3 * i + 2]};
      h.image.back() = {int(image[3 * i]), int(image[3 * i + 1]), int(image[3 * i + 2])};
      h.frozen.back() = frozen[i] != 0;
    }
    return h;
  }

  // Each row to the rank `destination[k]` names (collective); the rows that arrive, in rank order.
  CheckpointRows sent_to(const std::vector<int>& destination, const Comm& comm) const {
    std::vector<size_t> history_at(size() + 1, 0);
    for (size_t k = 0; k < size(); ++k) history_at[k + 1] = history_at[k] + history_lengths[k];
    std::vector<std::vector<char>> out(comm.size());
    for (size_t k = 0; k < size(); ++k) {
      std::vector<char>& o = out.at(destination.at(k));
      append_bytes(o, &gid[k], 1);
      for (size_t c = 0; c < columns.size(); ++c) append_bytes(o, columns[c].data() + k * widths[c], widths[c]);
      append_bytes(o, &history_lengths[k], 1);
      append_bytes(o, history.data() + 4 * history_at[k], 4 * history_lengths[k]);
    }
    const std::vector<std::vector<char>> in = comm.all_to_all(out);
    CheckpointRows rows;
    rows.names = names, rows.widths = widths, rows.columns.resize(columns.size());
    for (const std::vector<char>& bytes : in) {
      const char* at = bytes.data();
      const char* end = at + bytes.size();
      auto take = [&](auto& v, size_t n) { at = take_bytes(at, v, n); };
      while (at < end) {
        take(rows.gid, 1);
        for (size_t c = 0; c < columns.size(); ++c) take(rows.columns[c], widths[c]);
        take(rows.history_lengths, 1);
        take(rows.history, 4 * static_cast<size_t>(rows.history_lengths.back()));
      }
    }
    return rows;
  }
};

}  // namespace bagnold
