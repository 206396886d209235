#pragma once
/// Type-erased view of a described configuration (see parameter.hpp), so that the TOML reader,
/// the command-line parser and the HDF5 attribute writer are ordinary functions, not templates.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "dilatancy/core/parameter.hpp"

namespace dilatancy::core {

/// A described member. Optional doubles are parameters that may be left out (e.g. one of three
/// ways to give the damping); vectors are short explicit lists (e.g. grain positions).
struct FieldRef {
  std::string_view key;
  std::variant<double*, std::int64_t*, bool*, std::string*, std::optional<double>*,
               std::vector<double>*>
      target;
  std::string_view description;
  Bound bound;
};

using FieldList = std::vector<FieldRef>;

/// The fields of any struct that has a describe() overload, as references into `cfg`.
template <class Cfg>
FieldList fields_of(Cfg& cfg) {
  FieldList out;
  describe(cfg, [&out](std::string_view key, auto& member, std::string_view description,
                       Bound bound = bounds::finite) {
    out.push_back(FieldRef{key, &member, description, bound});
  });
  return out;
}

/// Parses `text` as the field's type and checks its bound; `where` names the source for the
/// message ("--C1", "model.C1 in run.toml"). Throws ConfigError naming key, value, allowed.
/// A vector is written "[1, 2.5, 3]" or "1,2.5,3".
void assign_from_text(const FieldRef& field, std::string_view text, std::string_view where);

/// Checks a numeric value against the field's bound, throwing ConfigError on failure.
void check_bound(const FieldRef& field, double value, std::string_view where);
/// The same for an integer field, showing the value as an integer.
void check_integer_bound(const FieldRef& field, std::int64_t value, std::string_view where);

/// The current value as TOML text (shortest round-trip for doubles; an unset optional is "").
std::string field_value_text(const FieldRef& field);

/// The field's key closest to `misspelt` among `fields` (empty when nothing is close).
std::string nearest_key(std::string_view misspelt, const std::vector<std::string_view>& keys);

}  // namespace dilatancy::core
