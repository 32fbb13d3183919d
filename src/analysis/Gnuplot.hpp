#pragma once
// Drawing PNGs with gnuplot from a script and its data files in one folder (host-only).
// A missing gnuplot or a failed drawing is reported, never fatal: the .gp and .dat files stay
// behind so that the plot can be redrawn by hand.
#include <string>

namespace bagnold::gnuplot {

// Absolute path of gnuplot on PATH, or "" when there is none.
std::string find_program();

// Script lines choosing pngcairo when this gnuplot has it and png otherwise, with `set output out`
// (the variable `out` defaults to default_png; render() passes a temporary name).
std::string png_terminal(const std::string& default_png, int width = 900, int height = 650);

// Runs `gnuplot -e "out='PNG.tmp'" SCRIPT` in dir and renames PNG.tmp to PNG when gnuplot succeeded
// and drew something. Returns whether PNG was written; prints a warning to stderr otherwise.
bool render(const std::string& gnuplot, const std::string& dir, const std::string& script, const std::string& png);

}  // namespace bagnold::gnuplot
