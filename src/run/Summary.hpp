#pragma once
// summary.txt: `key: value` lines in the order they are added, written last and atomically (a
// folder with summary.txt holds a finished run).
#include <cstdio>
#include <map>
#include <string>

namespace bagnold {

class Summary {
 public:
  void add(const std::string& key, const std::string& value) { text_ += key + ": " + value + "\n"; }
  void add(const std::string& key, const char* value) { add(key, std::string(value)); }
  void add(const std::string& key, long value) { add(key, std::to_string(value)); }
  void add(const std::string& key, int value) { add(key, std::to_string(value)); }
  // A number with a printf format ("%.3f"), or "nan" when it is not finite.
  void add(const std::string& key, const char* format, double value);
  void add_number(const std::string& key, double value) { add(key, "%.10g", value); }

  const std::string& text() const { return text_; }
  void write(const std::string& path) const;

 private:
  std::string text_;
};

// The `key: value` lines of a summary.txt (the last value of a repeated key); empty if unreadable.
std::map<std::string, std::string> read_summary(const std::string& path);

// h:mm:ss, or "--:--" for a time that is not finite or negative.
std::string format_duration(double seconds);

}  // namespace bagnold
