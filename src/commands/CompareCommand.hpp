#pragma once
#include <string>

namespace bagnold {

// `bagnold compare RUN_DIR`: a run's thermo.csv and final.dump against LAMMPS's log and dump, or
// against another run (the chaos floor). Prints relative energy differences and position RMS.
struct CompareOptions {
  std::string run_dir;
  std::string lammps_log;   // LAMMPS log with a thermo table (Step KinEng c_1 ...)
  std::string lammps_dump;  // LAMMPS dump at the run's last step
  std::string other_run;    // instead of LAMMPS: another bagnold run folder
  std::string steps = "100,1000";
};
int compare_command(const CompareOptions& options);

}  // namespace bagnold
