// Bad input: every kind of mistake in a scene or its data file gives an error naming the file,
// the line and the key, a non-zero exit code, and no output folder (reference: the contract in
// README.md). Runs the real `bagnold` executable.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "kernels/Precision.hpp"

namespace {

namespace fs = std::filesystem;

struct Outcome {
  int exit_code;
  std::string output;
};

Outcome run_bagnold(const std::string& args) {
  const std::string cmd = std::string(BAGNOLD_EXECUTABLE) + " run " + args + " --no-progress 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  std::string out;
  char buf[512];
  while (pipe && fgets(buf, sizeof buf, pipe)) out += buf;
  const int status = pipe ? pclose(pipe) : -1;
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

class SceneErrors : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("bagnold-errors-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    write("good.data", data_file({{1, 1, 1.0, 5.0, 5.0, 1.0}, {2, 1, 1.0, 7.0, 5.0, 1.0}, {3, 2, 1.0, 5.0, 5.0, 0.0}}));
  }
  void TearDown() override { fs::remove_all(dir_); }

  struct Atom {
    int id, type;
    double d, x, y, z;
  };
  static std::string data_file(const std::vector<Atom>& atoms) {
    std::string s = "test data\n\n" + std::to_string(atoms.size()) +
                    " atoms\n2 atom types\n0 10 xlo xhi\n0 10 ylo yhi\n-1 10 zlo zhi\n\nAtoms # sphere\n\n";
    for (const Atom& a : atoms)
      s += std::to_string(a.id) + " " + std::to_string(a.type) + " " + std::to_string(a.d) + " 1 " +
           std::to_string(a.x) + " " + std::to_string(a.y) + " " + std::to_string(a.z) + "\n";
    return s;
  }
  fs::path write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return dir_ / name;
  }
  // A valid scene; `replace` swaps one line (by its start) for another, `extra` appends to a table.
  std::string scene(const std::string& contact_extra = "", const std::string& run_extra = "",
                    const std::string& data = "good.data", const std::string& top_extra = "") {
    return top_extra + "name = \"t\"\n[particles]\nlammps_data = \"" + data + "\"\nfrozen_types = [2]\n" +
           "[contact]\nmodel = \"L\"\nmu = 0.5\n" + contact_extra + "[gravity]\ntheta = 20.0\n[run]\nsteps = 5\n" +
           run_extra + "[output]\ndir = \"" + (dir_ / "out").string() + "\"\n";
  }
  // Runs the scene and checks the failure: exit code, message parts, nothing written.
  void expect_error(const std::string& scene_text, const std::vector<std::string>& parts) {
    const fs::path path = write("scene.toml", scene_text);
    const Outcome r = run_bagnold(path.string());
    EXPECT_EQ(r.exit_code, 2) << r.output;
    for (const std::string& part : parts)
      EXPECT_NE(r.output.find(part), std::string::npos) << "missing '" << part << "' in: " << r.output;
    EXPECT_FALSE(fs::exists(dir_ / "out")) << "a failed run must write nothing";
  }
  fs::path dir_;
};

TEST_F(SceneErrors, ValidSceneRuns) {
  const fs::path path = write("scene.toml", scene());
  const Outcome r = run_bagnold(path.string());
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir_ / "out" / "thermo.csv"));
  EXPECT_TRUE(fs::exists(dir_ / "out" / "config.resolved.toml"));
}

// mixed and float run where they are built, and are a clear error where they are not
TEST_F(SceneErrors, PrecisionModesRunWhereBuilt) {
  for (const char* mode : {"mixed", "float"}) {
    const std::string text = scene("", std::string("precision = \"") + mode + "\"\n");
    if (bagnold::kAllPrecisions) {
      const Outcome r = run_bagnold(write("scene.toml", text).string());
      EXPECT_EQ(r.exit_code, 0) << mode << ": " << r.output;
      fs::remove_all(dir_ / "out");
    } else {
      expect_error(text, {"scene.toml:12:", "key 'run.precision'", "BAGNOLD_ALL_PRECISIONS=ON"});
    }
  }
}
TEST_F(SceneErrors, TomlSyntax) { expect_error(scene("kn = = 3\n"), {"scene.toml:8:"}); }
TEST_F(SceneErrors, UnknownKey) {
  expect_error(scene("kn_typo = 3\n"), {"scene.toml:8:", "key 'contact.kn_typo'", "unknown key"});
}
TEST_F(SceneErrors, UnknownTable) { expect_error(scene() + "[contactt]\nkn = 1\n", {"key 'contactt'", "unknown key"}); }
TEST_F(SceneErrors, WrongType) {
  expect_error(scene("kn = \"stiff\"\n"), {"scene.toml:8:", "key 'contact.kn'", "expected a number"});
}
TEST_F(SceneErrors, NegativeStiffness) {
  expect_error(scene("kn = -2e5\n"), {"scene.toml:8:", "key 'contact.kn'", "must be in"});
}
TEST_F(SceneErrors, OutOfRange) {
  expect_error(scene("kt_over_kn = -0.1\n"), {"scene.toml:8:", "key 'contact.kt_over_kn'"});
}
TEST_F(SceneErrors, UnknownChoice) {
  expect_error(scene("lever_arm = \"long\"\n"), {"scene.toml:8:", "key 'contact.lever_arm'", "half_distance"});
}
TEST_F(SceneErrors, TimeStepAboveTenthOfCollisionTime) {
  expect_error(scene("", "dt = 0.002\n"), {"scene.toml:12:", "key 'run.dt'", "t_col/10"});
}
TEST_F(SceneErrors, Overdamped) {
  expect_error(scene("gamma_n = 5000\n"), {"scene.toml:8:", "key 'contact.gamma_n'", "overdamps"});
}
TEST_F(SceneErrors, MissingDataFile) {
  expect_error(scene("", "", "nowhere.data"), {"scene.toml:3:", "key 'particles.lammps_data'", "not found"});
}
TEST_F(SceneErrors, FrozenTypeMatchesNothing) {
  std::string s = scene();
  s.replace(s.find("frozen_types = [2]"), 18, "frozen_types = [7]");
  expect_error(s, {"scene.toml:4:", "key 'particles.frozen_types'", "type 7"});
}
TEST_F(SceneErrors, BadDataLine) {
  write("bad.data",
        "test\n\n2 atoms\n0 10 xlo xhi\n0 10 ylo yhi\n0 10 zlo zhi\n\nAtoms\n\n1 1 1.0 1 5 5\n2 1 1.0 1 7 5 5\n");
  expect_error(scene("", "", "bad.data"), {"bad.data:10:", "7 or 10 columns"});
}
// Each rank keeps its share of the atoms the header counts, so a second count would leave atoms out.
TEST_F(SceneErrors, SecondAtomCountLine) {
  write("twice.data",
        "test\n\n2 atoms\n3 atoms\n0 10 xlo xhi\n0 10 ylo yhi\n0 10 zlo zhi\n\nAtoms\n\n1 1 1.0 1 5 5 5\n"
        "2 1 1.0 1 7 5 5\n3 1 1.0 1 3 5 5\n");
  expect_error(scene("", "", "twice.data"), {"twice.data:4:", "a second 'N atoms' line"});
}
// A repeated id is named at its second line; velocities of atoms not in the file are refused.
TEST_F(SceneErrors, RepeatedAtomIdAndUnknownVelocity) {
  write("repeat.data",
        "test\n\n3 atoms\n0 10 xlo xhi\n0 10 ylo yhi\n0 10 zlo zhi\n\nAtoms\n\n1 1 1.0 1 5 5 5\n"
        "2 1 1.0 1 7 5 5\n1 1 1.0 1 3 5 5\n");
  expect_error(scene("", "", "repeat.data"), {"repeat.data:12:", "atom id 1 appears twice"});
  write("unknown.data",
        "test\n\n2 atoms\n0 10 xlo xhi\n0 10 ylo yhi\n0 10 zlo zhi\n\nAtoms\n\n1 1 1.0 1 5 5 5\n"
        "2 1 1.0 1 7 5 5\n\nVelocities\n\n1 0 0 0 0 0 0\n9 0 0 0 0 0 0\n");
  expect_error(scene("", "", "unknown.data"), {"unknown.data:16:", "velocity for unknown atom id 9"});
}
TEST_F(SceneErrors, OverlappingParticles) {
  // far-apart grains first, so that reordering by cell moves the culprits (lines 12 and 13)
  write("overlap.data", data_file({{1, 1, 1.0, 8.0, 8.0, 1.0},
                                   {2, 1, 1.0, 1.0, 1.0, 1.0},
                                   {3, 1, 1.0, 1.5, 1.0, 1.0},
                                   {4, 1, 1.0, 5.0, 5.0, 1.0}}));
  std::string s = scene("", "", "overlap.data");
  s.replace(s.find("frozen_types = [2]"), 18, "frozen_types = []");
  expect_error(s, {"key 'particles.max_initial_overlap'", "particles 2 (", "overlap.data:12)", "and 3 (line 13)",
                   "overlap by 0.5"});
}

// Built scenes ([pile], [base], [[tilt]], [steady]) and --set overrides.
namespace {
std::string built(const std::string& extra, const std::string& out) {
  return "dimension = 3\n[base]\nkind = \"row\"\n[pile]\nlength = 6\nwidth = 6\nheight = 2\n[gravity]\ntheta = 20\n" +
         extra + "[run]\nsteps = 5\n[output]\ndir = \"" + out + "\"\n";
}
}  // namespace

TEST_F(SceneErrors, BuiltSceneRunsAndBothRampFormsLoad) {
  const std::string out = (dir_ / "out").string();
  for (const std::string ramp : {"[[tilt]]\nramp_to = 25\nduration = 3\n", "[[tilt]]\nramp_to = 25\nrate = 2\n",
                                 "[[tilt]]\nramp_to = 25\nfrom = 10\nrate = 2\nuntil = \"flowing\"\n"}) {
    const fs::path path = write("scene.toml", built(ramp, out));
    const Outcome r = run_bagnold(path.string());
    EXPECT_EQ(r.exit_code, 0) << ramp << r.output;
    EXPECT_TRUE(fs::exists(dir_ / "out" / "summary.txt")) << ramp;
    fs::remove_all(dir_ / "out");
  }
}
TEST_F(SceneErrors, PileNeedsExactlyOneOfHeightAndGrains) {
  std::string s = built("", (dir_ / "out").string());
  s.replace(s.find("height = 2"), 10, "height = 2\ngrains = 40");
  expect_error(s, {"scene.toml:8:", "key 'pile.grains'", "exactly one of pile.height"});
}
TEST_F(SceneErrors, UnknownBaseKind) {
  std::string s = built("", (dir_ / "out").string());
  s.replace(s.find("kind = \"row\""), 12, "kind = \"bumpy\"");
  expect_error(s, {"scene.toml:3:", "key 'base.kind'", "random_packing"});
}
TEST_F(SceneErrors, RampNeedsDurationOrRate) {
  expect_error(built("[[tilt]]\nramp_to = 25\n", (dir_ / "out").string()),
               {"scene.toml:11:", "key 'tilt[1].ramp_to'", "exactly one of duration and rate"});
}
TEST_F(SceneErrors, WaitingHoldShorterThanTheWindow) {
  expect_error(built("[[tilt]]\nuntil = \"steady\"\nduration = 10\n", (dir_ / "out").string()),
               {"scene.toml:12:", "key 'tilt[1].duration'", "shorter than steady.window"});
}
TEST_F(SceneErrors, UnknownKeyInATiltSegment) {
  expect_error(built("[[tilt]]\ntheta = 25\nduration = 3\nspeed = 1\n", (dir_ / "out").string()),
               {"scene.toml:13:", "key 'tilt[1].speed'", "unknown key"});
}
TEST_F(SceneErrors, TwoDimensionalSceneFromADataFile) {
  expect_error(scene("", "", "good.data", "dimension = 2\n"), {"scene.toml:1:", "key 'dimension'", "xz-plane"});
}
TEST_F(SceneErrors, BadOverrideNamesTheOverride) {
  const fs::path path = write("scene.toml", scene());
  const Outcome r = run_bagnold(path.string() + " --set contact.kn=-5");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("scene.toml (--set): key 'contact.kn'"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir_ / "out"));
}
TEST_F(SceneErrors, BoxTooShortForTheCutoffNamesThePileKey) {
  std::string s = built("", (dir_ / "out").string());
  s.replace(s.find("length = 6"), 10, "length = 2");
  expect_error(s, {"key 'pile.length'", "must exceed twice the neighbor cutoff"});
}

}  // namespace
