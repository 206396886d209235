#pragma once
/// A small streaming JSON writer for the tools' --json output. Doubles are written in the
/// shortest form that reads back to the same bits (std::to_chars), so a number printed by a
/// tool can be compared bit for bit with the library and the HDF5 files. A non-finite double
/// is written as null: JSON has no NaN, and we never print a number we cannot stand behind.
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace dilatancy::core {

class JsonWriter {
 public:
  JsonWriter& begin_object();
  JsonWriter& end_object();
  JsonWriter& begin_array();
  JsonWriter& end_array();
  JsonWriter& key(std::string_view k);

  JsonWriter& value(double v);
  JsonWriter& value(std::optional<double> v);
  JsonWriter& value(std::int64_t v);
  JsonWriter& value(int v) { return value(static_cast<std::int64_t>(v)); }
  JsonWriter& value(std::size_t v) { return value(static_cast<std::int64_t>(v)); }
  JsonWriter& value(bool v);
  JsonWriter& value(std::string_view v);
  JsonWriter& value(const char* v) { return value(std::string_view(v)); }
  JsonWriter& null();
  JsonWriter& array(std::span<const double> values);

  template <class T>
  JsonWriter& field(std::string_view k, const T& v) {
    key(k);
    return value(v);
  }

  /// The document so far, with a trailing newline once it is complete.
  [[nodiscard]] std::string str() const;

 private:
  void separate();
  std::string out_;
  std::vector<bool> first_in_scope_;  // one entry per open object/array
  bool after_key_ = false;
};

/// Shortest round-trip text of a double ("1e-05", "14", "0.1"); "nan"/"inf" never occur in
/// JSON because JsonWriter maps them to null, but this function spells them for tables.
std::string format_double(double v);

}  // namespace dilatancy::core
