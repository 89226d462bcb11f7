#pragma once
/// A streaming CSV reader (RFC 4180: quoted fields, doubled quotes, CRLF),
/// one record at a time, with line numbers for messages. Numbers are parsed
/// locale-independently with std::from_chars.
#include <istream>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace graspml::data {

class CsvReader {
 public:
  /// `name` is used in messages ("grasps.csv:17: ...").
  CsvReader(std::istream& in, std::string name, char delimiter = ',');
  /// Next record into `fields`; false at end of input. Throws DataError on an
  /// unterminated quote. Blank lines are skipped.
  bool next(std::vector<std::string>& fields);
  /// Line number where the last record returned by next() started (1-based).
  std::size_t line() const { return record_line_; }
  const std::string& name() const { return name_; }
  std::string where() const { return name_ + ":" + std::to_string(record_line_); }

 private:
  std::istream& in_;
  std::string name_;
  char delim_;
  std::size_t line_ = 0, record_line_ = 0;
};

/// Parse a finite double; false if `text` is not a complete number or not finite.
bool parse_finite(std::string_view text, double* out);

}  // namespace graspml::data
