#include "commands/CompareCommand.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "commands/LammpsCompare.hpp"

namespace bagnold {

int compare_command(const CompareOptions& o) {
  try {
    const std::filesystem::path run = o.run_dir;
    const auto ours = read_thermo_csv((run / "thermo.csv").string());
    const DumpFrame our_state = read_lammps_dump((run / "final.dump").string());
    const bool vs_run = !o.other_run.empty();
    const std::filesystem::path other = o.other_run;
    const auto theirs =
        vs_run ? read_thermo_csv((other / "thermo.csv").string()) : read_lammps_log_energies(o.lammps_log);
    const DumpFrame their_state = read_lammps_dump(vs_run ? (other / "final.dump").string() : o.lammps_dump);
    const char* name = vs_run ? "other run" : "LAMMPS";

    std::printf("%-8s %-10s %22s %22s %12s\n", "step", "quantity", "bagnold", name, "rel. diff");
    std::stringstream list(o.steps);
    std::string item;
    while (std::getline(list, item, ',')) {
      const long step = std::stol(item);
      if (!ours.count(step) || !theirs.count(step)) {
        std::fprintf(stderr, "bagnold compare: step %ld is not in both thermo tables\n", step);
        return 2;
      }
      const auto& a = ours.at(step);
      const auto& b = theirs.at(step);
      const char* what[2] = {"ke_trans", "ke_rot"};
      for (int k = 0; k < 2; ++k)
        std::printf("%-8ld %-10s %22.12g %22.12g %12.3e\n", step, what[k], a[k], b[k],
                    std::abs(a[k] - b[k]) / std::abs(b[k]));
    }
    if (our_state.step != their_state.step)
      std::printf("note: the dumps are at steps %ld and %ld\n", our_state.step, their_state.step);
    const StateDifference d = compare_states(our_state, their_state);
    std::printf("positions at step %ld: %ld atoms compared, %ld unmatched, RMS difference %.3e d, max %.3e d\n",
                our_state.step, d.compared, d.missing, d.rms_position, d.max_position);
    std::printf("velocities: RMS difference %.3e; angular velocities: RMS difference %.3e\n", d.rms_velocity,
                d.rms_omega);
    return d.missing == 0 ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bagnold compare: %s\n", e.what());
    return 2;
  }
}

}  // namespace bagnold
