#pragma once
/// Type-erased view of a described configuration (see parameter.hpp), so that the TOML reader,
/// the command-line parser and the HDF5 attribute writer are ordinary functions, not templates.
#include <cstdint>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "dilatancy/core/parameter.hpp"

namespace dilatancy::core {

struct FieldRef {
  std::string_view key;
  std::variant<double*, std::int64_t*, bool*, std::string*> target;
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
void assign_from_text(const FieldRef& field, std::string_view text, std::string_view where);

/// Checks a numeric value against the field's bound, throwing ConfigError on failure.
void check_bound(const FieldRef& field, double value, std::string_view where);

/// The current value as text (shortest round-trip for doubles).
std::string field_value_text(const FieldRef& field);

/// The field's key closest to `misspelt` among `fields` (empty when nothing is close).
std::string nearest_key(std::string_view misspelt, const std::vector<std::string_view>& keys);

}  // namespace dilatancy::core
