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

void assign_from_text(const FieldRef& field, std::string_view text, std::string_view where) {
  std::visit(
      [&](auto* target) {
        using T = std::remove_pointer_t<decltype(target)>;
        if constexpr (std::is_same_v<T, double>) {
          double v = 0;
          if (!parse_double(text, v)) reject(field, text, where, field.bound.allowed);
          check_bound(field, v, where);
          *target = v;
        } else if constexpr (std::is_same_v<T, std::int64_t>) {
          std::int64_t v = 0;
          const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
          if (ec != std::errc() || ptr != text.data() + text.size())
            reject(field, text, where, field.bound.allowed);
          check_bound(field, static_cast<double>(v), where);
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

std::string field_value_text(const FieldRef& field) {
  return std::visit(
      [](auto* target) -> std::string {
        using T = std::remove_pointer_t<decltype(target)>;
        if constexpr (std::is_same_v<T, double>) return format_double(*target);
        else if constexpr (std::is_same_v<T, std::int64_t>) return std::to_string(*target);
        else if constexpr (std::is_same_v<T, bool>) return *target ? "true" : "false";
        else return *target;
      },
      field.target);
}

}  // namespace dilatancy::core
