#pragma once
// Reading text files line by line, plain or gzip-compressed (zlib reads both), and splitting
// lines into words: shared by the LAMMPS data, dump and log readers.
#include <zlib.h>

#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace bagnold {

class TextLines {
 public:
  explicit TextLines(const std::string& path) : path_(path), file_(gzopen(path.c_str(), "rb")) {
    if (!file_) throw std::runtime_error(path + ": cannot open");
  }
  TextLines(const TextLines&) = delete;
  TextLines& operator=(const TextLines&) = delete;
  ~TextLines() { gzclose(file_); }

  // The next line without its line ending; false at the end of the file.
  bool next(std::string& line) {
    line.clear();
    char buf[4096];
    while (gzgets(file_, buf, sizeof buf)) {
      line += buf;
      if (line.back() == '\n') break;
    }
    if (line.empty()) return false;
    ++number_;
    while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.pop_back();
    return true;
  }
  long number() const { return number_; }  // of the line last read, from 1
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  gzFile file_;
  long number_ = 0;
};

inline std::vector<std::string> split_words(const std::string& s) {
  std::istringstream in(s);
  std::vector<std::string> out;
  std::string w;
  while (in >> w) out.push_back(w);
  return out;
}

}  // namespace bagnold
