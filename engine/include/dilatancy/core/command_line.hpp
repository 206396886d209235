#pragma once
/// Command-line arguments of the form `--name value`, `--name=value` and `--switch`.
/// Flags are consumed as the tool asks for them; whatever is left is an error naming it,
/// with the nearest known flag as a suggestion.
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "dilatancy/core/fields.hpp"

namespace dilatancy::core {

class CommandLine {
 public:
  CommandLine(int argc, const char* const* argv, int first);

  /// A boolean switch (`--json`); true when present.
  bool take_switch(std::string_view name);
  /// The value of `--name value` or `--name=value`; ConfigError when the value is missing.
  std::optional<std::string> take_option(std::string_view name);
  /// Every value of a repeatable option (`--set a=1 --set b=2`), in order.
  std::vector<std::string> take_all(std::string_view name);
  /// Every remaining argument that does not start with "--", in order.
  std::vector<std::string> take_positionals();
  /// Assigns `--key value` for each described field (underscores may be written as dashes).
  void apply(const FieldList& fields);
  /// ConfigError for any argument not consumed, suggesting the nearest of `known`.
  void require_all_consumed(const std::vector<std::string>& known) const;

 private:
  struct Arg {
    std::string text;
    bool used = false;
  };
  std::optional<std::string> find_option(std::string_view name);
  std::vector<Arg> args_;
};

/// Checks, before any work, that `path` (given with `flag`, e.g. "--out") can name an output
/// file: ConfigError when it is a folder or its folder does not exist, so that a typo is
/// refused at once rather than after a long run fails to move its result into place.
void require_output_file(const std::filesystem::path& path, std::string_view flag);

/// argv joined by spaces, for provenance.
std::string joined_command_line(int argc, const char* const* argv);

/// Flag spelling of a key: "U_min" → "--U-min". Both spellings are accepted.
std::string flag_for_key(std::string_view key);

}  // namespace dilatancy::core
