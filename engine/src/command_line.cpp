#include "dilatancy/core/command_line.hpp"

#include <algorithm>

#include "dilatancy/core/error.hpp"

namespace dilatancy::core {

std::string flag_for_key(std::string_view key) {
  std::string flag = "--";
  for (const char c : key) flag += (c == '_') ? '-' : c;
  return flag;
}

void require_output_file(const std::filesystem::path& path, std::string_view flag) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw ConfigError(std::string(flag) + " " + path.string() +
                      ": is a folder, expected the name of the file to write");
  const std::filesystem::path folder = path.parent_path();
  if (!folder.empty() && !std::filesystem::is_directory(folder, ec))
    throw ConfigError(std::string(flag) + " " + path.string() + ": folder " + folder.string() +
                      " does not exist");
}

std::string joined_command_line(int argc, const char* const* argv) {
  std::string line;
  for (int i = 0; i < argc; ++i) {
    if (i > 0) line.push_back(' ');
    line.append(argv[i]);
  }
  return line;
}

CommandLine::CommandLine(int argc, const char* const* argv, int first) {
  for (int i = first; i < argc; ++i) args_.push_back({argv[i], false});
}

bool CommandLine::take_switch(std::string_view name) {
  bool found = false;
  for (auto& a : args_) {
    if (!a.used && a.text == name) {
      a.used = true;
      found = true;
    }
  }
  return found;
}

std::optional<std::string> CommandLine::find_option(std::string_view name) {
  std::vector<std::string> values = take_all(name);
  if (values.empty()) return std::nullopt;
  return values.back();  // the last occurrence wins, as in most tools
}

std::optional<std::string> CommandLine::take_option(std::string_view name) {
  return find_option(name);
}

std::vector<std::string> CommandLine::take_all(std::string_view name) {
  std::vector<std::string> values;
  for (std::size_t i = 0; i < args_.size(); ++i) {
    auto& a = args_[i];
    if (a.used) continue;
    if (a.text == name) {
      if (i + 1 >= args_.size() || args_[i + 1].used)
        throw ConfigError(std::string(name) + ": missing value");
      a.used = true;
      args_[i + 1].used = true;
      values.push_back(args_[i + 1].text);
      ++i;
    } else if (a.text.size() > name.size() && a.text.compare(0, name.size(), name) == 0 &&
               a.text[name.size()] == '=') {
      a.used = true;
      values.push_back(a.text.substr(name.size() + 1));
    }
  }
  return values;
}

std::vector<std::string> CommandLine::take_positionals() {
  std::vector<std::string> out;
  for (auto& a : args_) {
    if (!a.used && !(a.text.size() >= 2 && a.text[0] == '-' && a.text[1] == '-')) {
      a.used = true;
      out.push_back(a.text);
    }
  }
  return out;
}

void CommandLine::apply(const FieldList& fields) {
  for (const auto& field : fields) {
    const std::string exact = "--" + std::string(field.key);
    const std::string dashed = flag_for_key(field.key);
    for (const auto& flag : {exact, dashed}) {
      if (auto value = find_option(flag)) assign_from_text(field, *value, flag);
      if (dashed == exact) break;
    }
  }
}

void CommandLine::require_all_consumed(const std::vector<std::string>& known) const {
  for (const auto& a : args_) {
    if (a.used) continue;
    std::string flag = a.text.substr(0, a.text.find('='));
    std::vector<std::string_view> candidates(known.begin(), known.end());
    const std::string suggestion = nearest_key(flag, candidates);
    std::string message = "unknown argument '" + a.text + "'";
    if (!suggestion.empty()) message += "; did you mean " + suggestion + "?";
    message += " (see --help)";
    throw ConfigError(message);
  }
}

}  // namespace dilatancy::core
