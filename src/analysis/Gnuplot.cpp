#include "analysis/Gnuplot.hpp"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <vector>

namespace bagnold::gnuplot {

namespace fs = std::filesystem;

std::string find_program() {
  const char* path = std::getenv("PATH");
  const std::string dirs = path ? path : "";
  std::size_t start = 0;
  while (start <= dirs.size()) {
    std::size_t colon = dirs.find(':', start);
    if (colon == std::string::npos) colon = dirs.size();
    const std::string dir = dirs.substr(start, colon - start);
    const std::string candidate = (dir.empty() ? "." : dir) + "/gnuplot";
    std::error_code ec;
    if (access(candidate.c_str(), X_OK) == 0 && fs::is_regular_file(candidate, ec)) return candidate;
    start = colon + 1;
  }
  return "";
}

std::string png_terminal(const std::string& default_png, int width, int height) {
  const std::string size = std::to_string(width) + "," + std::to_string(height);
  return "if (!exists(\"out\")) out = \"" + default_png + "\"\n" +
         "if (strstrt(GPVAL_TERMINALS, \"pngcairo\") > 0) {\n"
         "  set terminal pngcairo noenhanced size " +
         size +
         " font \"sans,11\"\n"
         "} else {\n"
         "  set terminal png noenhanced size " +
         size +
         "\n"
         "}\n"
         "set output out\n";
}

namespace {

// fork + exec in dir with stdin from /dev/null; the exit status, or -1 when it could not run.
int run_in(const std::string& dir, const std::vector<std::string>& args) {
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  std::fflush(nullptr);
  const pid_t pid = fork();
  if (pid < 0) return -1;
  if (pid == 0) {  // child: async-signal-safe calls only
    const int null_fd = open("/dev/null", O_RDONLY);
    if (null_fd >= 0) dup2(null_fd, STDIN_FILENO);
    if (chdir(dir.c_str()) != 0) _exit(127);
    execv(argv[0], argv.data());
    _exit(127);
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace

bool render(const std::string& gnuplot, const std::string& dir, const std::string& script, const std::string& png) {
  const fs::path tmp = fs::path(dir) / (png + ".tmp"), final_path = fs::path(dir) / png;
  std::error_code ec;
  if (gnuplot.empty()) {
    std::fprintf(stderr, "warning: gnuplot is not on PATH: no %s (cd %s && gnuplot %s)\n", png.c_str(), dir.c_str(),
                 script.c_str());
    return false;
  }
  const int status = run_in(dir, {gnuplot, "-e", "out='" + png + ".tmp'", script});
  if (status == 0 && fs::file_size(tmp, ec) > 0 && !ec) {
    fs::rename(tmp, final_path, ec);
    if (!ec) return true;
  }
  fs::remove(tmp, ec);
  std::fprintf(stderr, "warning: gnuplot failed on %s/%s: no %s\n", dir.c_str(), script.c_str(), png.c_str());
  return false;
}

}  // namespace bagnold::gnuplot
