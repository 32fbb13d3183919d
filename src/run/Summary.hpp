#pragma once
// summary.txt: `key: value` lines in the order they are added, written last and atomically (a
// folder with summary.txt holds a finished run); run-summary.json beside it holds the same for
// Python and other tools.
#include <cstdio>
#include <map>
#include <string>
#include <vector>

namespace bagnold {

class Summary {
 public:
  void add(const std::string& key, const std::string& value) { entries_.push_back({key, value, Kind::Text}); }
  void add(const std::string& key, const char* value) { add(key, std::string(value)); }
  void add(const std::string& key, long value) { entries_.push_back({key, std::to_string(value), Kind::Integer}); }
  void add(const std::string& key, int value) { add(key, static_cast<long>(value)); }
  // A number with a printf format ("%.3f"), or "nan" when it is not finite (null in JSON).
  void add(const std::string& key, const char* format, double value);
  void add_number(const std::string& key, double value) { add(key, "%.10g", value); }

  std::string text() const;  // summary.txt
  std::string json() const;  // run-summary.json: the same entries, numbers as numbers, a repeated key as a list
  // DIR/run-summary.json, then DIR/summary.txt (the file that marks the run finished), each atomically
  void write(const std::string& dir) const;

 private:
  enum class Kind { Text, Integer, Real };
  struct Entry {
    std::string key, value;
    Kind kind;
  };
  std::vector<Entry> entries_;
};

// The `key: value` lines of a summary.txt (the last value of a repeated key); empty if unreadable.
std::map<std::string, std::string> read_summary(const std::string& path);

// h:mm:ss, or "--:--" for a time that is not finite or negative.
std::string format_duration(double seconds);

}  // namespace bagnold
