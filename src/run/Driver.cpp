#include "run/Driver.hpp"

#include <filesystem>
#include <iostream>

#include "run/BackendChoice.hpp"
#include "run/Run.hpp"

namespace bagnold {

int run_scene(const RunOptions& options) {
  try {
    std::vector<std::string> overrides = options.overrides;
    if (!options.from.empty()) {  // as the key, but relative to the working folder
      const std::filesystem::path from = std::filesystem::absolute(options.from);
      overrides.push_back("particles.warm_start=\"" + from.string() + "\"");
    }
    Scene scene = load_scene(options.scene_path, overrides);
    if (!scene.particles.warm_start.empty() && options.restart_dir.empty()) {  // the state is prepared already
      std::vector<TiltSegment> kept;
      for (const TiltSegment& g : scene.tilt)
        if (!g.cold_start_only) kept.push_back(g);
      scene.tilt = kept;
    }
    if (options.steps >= 0) scene.run.steps = options.steps;
    if (!options.out_dir.empty()) scene.output.dir = options.out_dir;
    if (options.thermo_every > 0) scene.run.thermo_every = options.thermo_every;
    if (options.position_jitter >= 0) scene.particles.position_jitter = options.position_jitter;
    // the run on one execution space, in the scene's precision (the one place it is chosen)
    auto run_on = [&](auto space, const RunOptions& chosen, const char* name) {
      return on_precision(scene.run.precision, [&](auto precision) {
        return Run<decltype(space), decltype(precision)::value>(scene, chosen, name).execute();
      });
    };
    const std::string& b = options.backend;
#ifdef KOKKOS_ENABLE_CUDA
    if (b == "cuda" || b == "default") return run_on(Kokkos::Cuda(), options, "Cuda");
#endif
#ifdef KOKKOS_ENABLE_OPENMP
    if (b == "openmp" || b == "default") {
      RunOptions chosen = options;
      const Comm& comm = options.comm;
      const BackendChoice choice =
          choose_host_backend(b == "openmp", options.threads_named, Kokkos::OpenMP::concurrency(), [&] {
            // read on the root alone: a checkpoint's count costs reading the whole file
            return comm.max(comm.is_root() ? grains_at_start(scene, options.restart_dir) : 0L) / comm.size();
          });
#ifdef KOKKOS_ENABLE_SERIAL
      chosen.backend_pick = choice.why;
      if (choice.serial) return run_on(Kokkos::Serial(), chosen, "Serial");
#endif
      return run_on(Kokkos::OpenMP(), chosen, "OpenMP");
    }
#endif
#ifdef KOKKOS_ENABLE_SERIAL
    if (b == "serial" || b == "default") return run_on(Kokkos::Serial(), options, "Serial");
#endif
    std::cerr << "bagnold: backend '" << b << "' is not enabled in this build\n";
    return 2;
  } catch (const SceneError& e) {  // these three are the same on every rank: the root says it once
    if (options.comm.is_root()) std::cerr << "bagnold: error: " << e.what() << "\n";
    return 2;
  } catch (const NumericalError& e) {
    if (options.comm.is_root()) std::cerr << "\nbagnold: numerical failure: " << e.what() << "\n";
    return 3;
  } catch (const CheckpointError& e) {
    if (options.comm.is_root()) std::cerr << "bagnold: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "\nbagnold: " << (options.comm.size() > 1 ? "rank " + std::to_string(options.comm.rank()) + ": " : "")
              << e.what() << "\n";
    return 1;
  }
}

}  // namespace bagnold
