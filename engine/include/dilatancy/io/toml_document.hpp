#pragma once
/// A TOML configuration file, read into described structs table by table. Every key must be
/// known to some table the tool reads, so a misspelt key is an error (with a suggestion),
/// never silently ignored.
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

#include "dilatancy/core/fields.hpp"

namespace dilatancy::io {

class TomlDocument {
 public:
  /// Parses the file; ConfigError naming the file (and line) when it is missing or malformed.
  explicit TomlDocument(const std::filesystem::path& file);
  ~TomlDocument();
  TomlDocument(TomlDocument&&) noexcept;
  TomlDocument& operator=(TomlDocument&&) noexcept;

  /// Assigns the keys present in `[table]` to the fields; type and bound errors name
  /// "table.key", the value, what is allowed and the file.
  void read(std::string_view table, const core::FieldList& fields);
  /// ConfigError for any table or key that no read() consumed.
  void require_all_consumed() const;

  [[nodiscard]] const std::filesystem::path& path() const noexcept { return path_; }

 private:
  struct Impl;
  std::filesystem::path path_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dilatancy::io
