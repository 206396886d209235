#include "dilatancy/core/fields.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <string>

#include "dilatancy/core/error.hpp"
#include "dilatancy/core/json_writer.hpp"

namespace dilatancy::core {

std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      const bool same = std::tolower(static_cast<unsigned char>(a[i - 1])) ==
                        std::tolower(static_cast<unsigned char>(b[j - 1]));
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (same ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

std::string nearest_key(std::string_view misspelt, const std::vector<std::string_view>& keys) {
  std::string best;
  std::size_t best_distance = std::max<std::size_t>(2, misspelt.size() / 3) + 1;
  for (const auto key : keys) {
    const std::size_t d = edit_distance(misspelt, key);
    if (d < best_distance) {
      best_distance = d;
      best = key;
    }
  }
  return best;
}

namespace {

[[noreturn]] void reject(const FieldRef& field, std::string_view text, std::string_view where,
                         std::string_view expected) {
  throw ConfigError(std::string(where) + " = " + std::string(text) + ": expected " +
                    std::string(expected) + " (" + std::string(field.description) + ")");
}

bool parse_double(std::string_view text, double& out) {
  const char* begin = text.data();
  const char* end = text.data() + text.size();
  if (begin != end && *begin == '+') ++begin;
  const auto [ptr, ec] = std::from_chars(begin, end, out);
  return ec == std::errc() && ptr == end;
}

}  // namespace

void check_bound(const FieldRef& field, double value, std::string_view where) {
  if (!field.bound.admits(value)) reject(field, format_double(value), where, field.bound.allowed);
}

void check_integer_bound(const FieldRef& field, std::int64_t value, std::string_view where) {
  // Shown as written (100000000, not 1e+08); the bound itself is a double.
  if (!field.bound.admits(static_cast<double>(value)))
    reject(field, std::to_string(value), where, field.bound.allowed);
}

void assign_from_text(const FieldRef& field, std::string_view text, std::string_view where) {
  auto parse_checked_double = [&](std::string_view t) {
    double v = 0;
    if (!parse_double(t, v)) reject(field, t, where, field.bound.allowed);
    check_bound(field, v, where);
    return v;
  };
  std::visit(
      [&](auto* target) {
        using T = std::remove_pointer_t<decltype(target)>;
        if constexpr (std::is_same_v<T, double>) {
          *target = parse_checked_double(text);
        } else if constexpr (std::is_same_v<T, std::optional<double>>) {
          *target = parse_checked_double(text);
        } else if constexpr (std::is_same_v<T, std::vector<double>>) {
          std::string_view list = text;
          if (!list.empty() && list.front() == '[') list.remove_prefix(1);
          if (!list.empty() && list.back() == ']') list.remove_suffix(1);
          std::vector<double> values;
          while (!list.empty()) {
            const auto comma = list.find(',');
            std::string_view item = list.substr(0, comma);
            while (!item.empty() && item.front() == ' ') item.remove_prefix(1);
            while (!item.empty() && item.back() == ' ') item.remove_suffix(1);
            values.push_back(parse_checked_double(item));
            if (comma == std::string_view::npos) break;
            list.remove_prefix(comma + 1);
          }
          *target = std::move(values);
        } else if constexpr (std::is_same_v<T, std::int64_t>) {
          std::int64_t v = 0;
          const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
          if (ec != std::errc() || ptr != text.data() + text.size())
            reject(field, text, where, field.bound.allowed);
          check_integer_bound(field, v, where);
          *target = v;
        } else if constexpr (std::is_same_v<T, bool>) {
          if (text == "true" || text == "1") *target = true;
          else if (text == "false" || text == "0") *target = false;
          else reject(field, text, where, "true or false");
        } else {
          *target = std::string(text);
        }
      },
      field.target);
}

namespace {
// format_double writes −0.0 as "-0", which TOML reads as the integer 0: the sign would be lost
// in a scene written and read back (found by the scene_toml fuzzer's round-trip property).
std::string toml_double(double v) { return v == 0.0 && std::signbit(v) ? "-0.0" : format_double(v); }
}  // namespace

std::string field_value_text(const FieldRef& field) {
  return std::visit(
      [](auto* target) -> std::string {
        using T = std::remove_pointer_t<decltype(target)>;
        if constexpr (std::is_same_v<T, double>) return toml_double(*target);
        else if constexpr (std::is_same_v<T, std::optional<double>>)
          return *target ? toml_double(**target) : std::string();
        else if constexpr (std::is_same_v<T, std::vector<double>>) {
          std::string out = "[";
          for (std::size_t i = 0; i < target->size(); ++i)
            out += (i ? ", " : "") + toml_double((*target)[i]);
          return out + "]";
        } else if constexpr (std::is_same_v<T, std::int64_t>) return std::to_string(*target);
        else if constexpr (std::is_same_v<T, bool>) return *target ? "true" : "false";
        else {
          std::string quoted = "\"";
          for (const char c : *target) {
            if (c == '"' || c == '\\') quoted += '\\';
            quoted += c;
          }
          return quoted + "\"";
        }
      },
      field.target);
}

}  // namespace dilatancy::core
