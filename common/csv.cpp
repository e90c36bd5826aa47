// CSV writer (common/csv.hpp).
#include "common/csv.hpp"

#include <iomanip>

namespace mhgame::csv {

std::string quoted(std::string_view text) {
  if (text.find_first_of(",\"\r\n") == std::string_view::npos) return std::string(text);
  std::string out = "\"";
  for (const char c : text) {
    if (c == '"') out += '"';
    out += c;
  }
  out += '"';
  return out;
}

Writer::Writer(std::ostream& os, int precision) : os_(os) {
  os_ << std::setprecision(precision);
}

void Writer::header(std::initializer_list<std::string_view> names) {
  for (const std::string_view name : names) cell(name);
  endRow();
}

Writer& Writer::cell(double v) {
  separate();
  os_ << v;
  return *this;
}

Writer& Writer::cell(std::string_view text) {
  separate();
  os_ << quoted(text);
  return *this;
}

void Writer::endRow() {
  os_ << '\n';
  row_started_ = false;
}

void Writer::separate() {
  if (row_started_) os_ << ',';
  row_started_ = true;
}

}  // namespace mhgame::csv
