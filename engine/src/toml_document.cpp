#include "dilatancy/io/toml_document.hpp"

#include <map>
#include <set>
#include <sstream>
#include <toml++/toml.h>

#include "dilatancy/core/error.hpp"
#include "dilatancy/core/json_writer.hpp"

namespace dilatancy::io {

namespace {
std::string one_line(const std::string& text);
}  // namespace

struct TomlDocument::Impl {
  toml::table root;
  std::map<std::string, std::vector<std::string>, std::less<>> keys_read;  // table → its known keys
  std::set<std::string, std::less<>> consumed;                            // "table.key"
};

TomlDocument::TomlDocument(const std::filesystem::path& file) : path_(file), impl_(new Impl) {
  std::error_code ec;
  if (std::filesystem::is_directory(file, ec))
    throw core::ConfigError(file.string() + ": is a folder, expected a configuration file");
  if (!std::filesystem::is_regular_file(file, ec))
    throw core::ConfigError(file.string() + ": no such configuration file");
  try {
    impl_->root = toml::parse_file(file.string());
  } catch (const toml::parse_error& e) {
    std::ostringstream msg;
    msg << file.string() << ":" << e.source().begin.line << ":" << e.source().begin.column
        << ": not valid TOML: " << e.description();
    throw core::ConfigError(one_line(msg.str()));
  }
}

TomlDocument::~TomlDocument() = default;
TomlDocument::TomlDocument(TomlDocument&&) noexcept = default;
TomlDocument& TomlDocument::operator=(TomlDocument&&) noexcept = default;

namespace {

/// A line break, with the blanks around it, becomes one space: every error is one line (the
/// exit-2 contract of tool_main.hpp), and toml++ prints a long array on indented lines.
std::string one_line(const std::string& text) {
  std::string out;
  for (std::size_t i = 0; i < text.size();) {
    if (text[i] != '\n' && text[i] != '\r') {
      out.push_back(text[i++]);
      continue;
    }
    while (!out.empty() && (out.back() == ' ' || out.back() == '\t')) out.pop_back();
    while (i < text.size() && (text[i] == '\n' || text[i] == '\r' || text[i] == ' ' || text[i] == '\t')) ++i;
    out.push_back(' ');
  }
  return out;
}

std::string type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::table: return "a table";
    case toml::node_type::array: return "an array";
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a float";
    case toml::node_type::boolean: return "a boolean";
    default: return "a date/time";
  }
}

/// The value as the message shows it: on one line (a table or an array of tables prints
/// several), and cut short past 60 characters (a list of 1000 positions given as a scalar).
std::string node_text(const toml::node& n) {
  std::ostringstream s;
  n.visit([&s](const auto& v) { s << v; });
  std::string text = one_line(s.str());
  if (text.size() > 60) text = text.substr(0, 57) + "...";
  return text;
}

}  // namespace

void TomlDocument::read(std::string_view table, const core::FieldList& fields) {
  auto& known = impl_->keys_read[std::string(table)];
  for (const auto& f : fields) known.emplace_back(f.key);

  const toml::node* node = impl_->root.get(table);
  if (node == nullptr) return;
  const toml::table* tbl = node->as_table();
  if (tbl == nullptr)
    throw core::ConfigError(path_.string() + ": '" + std::string(table) + "' = " +
                            node_text(*node) + ": expected a table [" + std::string(table) + "]");

  for (const auto& field : fields) {
    const toml::node* v = tbl->get(field.key);
    if (v == nullptr) continue;
    const std::string where = std::string(table) + "." + std::string(field.key) + " in " +
                              path_.string();
    impl_->consumed.insert(std::string(table) + "." + std::string(field.key));
    std::visit(
        [&](auto* target) {
          using T = std::remove_pointer_t<decltype(target)>;
          auto wrong_type_of = [&](const toml::node& n, const std::string& at,
                                   std::string_view expected) {
            throw core::ConfigError(at + " = " + node_text(n) + " (" + type_name(n) +
                                    "): expected " + std::string(expected));
          };
          auto wrong_type = [&](std::string_view expected) { wrong_type_of(*v, where, expected); };
          auto number = [&](const toml::node& n, const std::string& at) {
            if (!n.is_number()) wrong_type_of(n, at, field.bound.allowed);
            const double x = n.is_integer() ? static_cast<double>(*n.value<std::int64_t>())
                                            : *n.value<double>();
            core::check_bound(field, x, at);
            return x;
          };
          if constexpr (std::is_same_v<T, double> || std::is_same_v<T, std::optional<double>>) {
            *target = number(*v, where);
          } else if constexpr (std::is_same_v<T, std::vector<double>>) {
            const toml::array* array = v->as_array();
            if (array == nullptr) wrong_type("an array of numbers");
            std::vector<double> values;
            for (std::size_t i = 0; i < array->size(); ++i)
              values.push_back(number(*array->get(i), where + " [element " + std::to_string(i) + "]"));
            *target = std::move(values);
          } else if constexpr (std::is_same_v<T, std::int64_t>) {
            if (!v->is_integer()) wrong_type(field.bound.allowed);
            const auto x = *v->value<std::int64_t>();
            core::check_integer_bound(field, x, where);
            *target = x;
          } else if constexpr (std::is_same_v<T, bool>) {
            if (!v->is_boolean()) wrong_type("true or false");
            *target = *v->value<bool>();
          } else {
            if (!v->is_string()) wrong_type("a string");
            *target = *v->value<std::string>();
          }
        },
        field.target);
  }
}

void TomlDocument::require_all_consumed() const {
  std::vector<std::string_view> tables;
  for (const auto& [name, keys] : impl_->keys_read) tables.push_back(name);
  for (const auto& [k, v] : impl_->root) {
    const std::string name(k.str());
    const auto known = impl_->keys_read.find(name);
    if (known == impl_->keys_read.end() || !v.is_table()) {
      std::string msg = path_.string() + ": unknown " + (v.is_table() ? "table [" + name + "]"
                                                                       : "key '" + name + "'");
      const std::string near = core::nearest_key(name, tables);
      if (!near.empty()) msg += "; did you mean [" + near + "]?";
      msg += " (known tables:";
      for (const auto t : tables) msg += " [" + std::string(t) + "]";
      throw core::ConfigError(msg + ")");
    }
    std::vector<std::string_view> keys(known->second.begin(), known->second.end());
    for (const auto& [key, value] : *v.as_table()) {
      const std::string full = name + "." + std::string(key.str());
      if (impl_->consumed.contains(full)) continue;
      std::string msg = path_.string() + ": unknown key " + full;
      const std::string near = core::nearest_key(key.str(), keys);
      if (!near.empty()) msg += "; did you mean " + name + "." + near + "?";
      throw core::ConfigError(msg);
    }
  }
}

}  // namespace dilatancy::io
