#pragma once
// What a step of `bagnold run` writes, decided in one place, and whether velocity-Verlet's
// closing half-kick must be done first.
namespace bagnold {

struct DueOutputs {
  bool sample = false;      // a profile sample (the step's force pass also sums the stress)
  bool thermo = false;      // a thermo.csv row (and the regime monitor)
  bool dump = false;        // dump.N.txt
  bool snapshot = false;    // a particle snapshot in run.h5
  bool checkpoint = false;  // checkpoint.bin
  bool stop = false;        // the run may end here (stop_when's sampling time is over)
  bool signal = false;      // SIGINT or SIGTERM arrived
  // Every output reads velocities: the closing half-kick goes into the next step's drift pass
  // (one pass over the grains instead of two) only when nothing does.
  bool needs_finished_kick() const { return sample || thermo || dump || snapshot || checkpoint || stop || signal; }
};

class OutputSchedule {
 public:
  OutputSchedule(long steps, long thermo_every, long dump_every, long snapshot_every, long checkpoint_every)
      : steps_(steps),
        thermo_every_(thermo_every),
        dump_every_(dump_every),
        snapshot_every_(snapshot_every),
        checkpoint_every_(checkpoint_every) {}

  // The fixed intervals; the Run adds sampling, stopping and signals, which depend on the flow.
  DueOutputs at(long step) const {
    DueOutputs due;
    due.thermo = every(step, thermo_every_) || step == steps_;
    due.dump = every(step, dump_every_);
    due.snapshot = every(step, snapshot_every_);
    due.checkpoint = every(step, checkpoint_every_);
    return due;
  }

 private:
  static bool every(long step, long interval) { return interval > 0 && step % interval == 0; }
  long steps_, thermo_every_, dump_every_, snapshot_every_, checkpoint_every_;
};

}  // namespace bagnold
