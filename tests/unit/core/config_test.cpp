// Configuration read through describe(): TOML files and command-line flags, with errors that
// name the key, the value and what is allowed.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include "dilatancy/core/command_line.hpp"
#include "dilatancy/core/error.hpp"
#include "dilatancy/core/fields.hpp"
#include "dilatancy/io/toml_document.hpp"

namespace dilatancy {
namespace {

struct Sample {
  double ratio = 0.5;
  double positive = 1.0;
  std::int64_t count = 3;
  bool flag = false;
  std::string name = "x";
};
template <class Field>
void describe(Sample& s, Field&& field) {
  field("ratio", s.ratio, "a ratio", core::bounds::unit_interval_open_closed);
  field("positive", s.positive, "a positive number", core::bounds::positive);
  field("count", s.count, "a count", core::bounds::at_least_two);
  field("flag", s.flag, "a flag");
  field("name", s.name, "a name");
}

std::filesystem::path write_file(const std::string& name, const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() / ("dilatancy_config_test_" + name);
  std::ofstream(path) << text;
  return path;
}

std::string error_of(const auto& action) {
  try {
    action();
  } catch (const core::ConfigError& e) {
    return e.what();
  }
  return "no error";
}

TEST(TomlDocument, ReadsKnownKeysOfATable) {
  const auto file = write_file("ok.toml", "[sample]\nratio = 1\npositive = 2.5\ncount = 7\n"
                                          "flag = true\nname = \"abc\"\n");
  Sample s;
  io::TomlDocument doc(file);
  doc.read("sample", core::fields_of(s));
  doc.require_all_consumed();
  EXPECT_EQ(s.ratio, 1.0);  // an integer is a valid double
  EXPECT_EQ(s.positive, 2.5);
  EXPECT_EQ(s.count, 7);
  EXPECT_TRUE(s.flag);
  EXPECT_EQ(s.name, "abc");
}

TEST(TomlDocument, ErrorsNameKeyValueAndWhatIsAllowed) {
  Sample s;
  const auto out_of_range = write_file("range.toml", "[sample]\nratio = 1.5\n");
  const std::string e1 = error_of([&] { io::TomlDocument(out_of_range).read("sample", core::fields_of(s)); });
  EXPECT_NE(e1.find("sample.ratio"), std::string::npos) << e1;
  EXPECT_NE(e1.find("1.5"), std::string::npos) << e1;
  EXPECT_NE(e1.find("(0, 1]"), std::string::npos) << e1;

  const auto nan = write_file("nan.toml", "[sample]\npositive = nan\n");
  const std::string e2 = error_of([&] { io::TomlDocument(nan).read("sample", core::fields_of(s)); });
  EXPECT_NE(e2.find("sample.positive"), std::string::npos) << e2;

  const auto wrong_type = write_file("type.toml", "[sample]\ncount = 2.5\n");
  const std::string e3 = error_of([&] { io::TomlDocument(wrong_type).read("sample", core::fields_of(s)); });
  EXPECT_NE(e3.find("an integer >= 2"), std::string::npos) << e3;

  const auto misspelt = write_file("spell.toml", "[sample]\nratoi = 0.2\n");
  const std::string e4 = error_of([&] {
    io::TomlDocument doc(misspelt);
    doc.read("sample", core::fields_of(s));
    doc.require_all_consumed();
  });
  EXPECT_NE(e4.find("unknown key sample.ratoi; did you mean sample.ratio?"), std::string::npos) << e4;

  const auto unknown_table = write_file("table.toml", "[sampel]\nratio = 0.2\n");
  const std::string e5 = error_of([&] {
    io::TomlDocument doc(unknown_table);
    doc.read("sample", core::fields_of(s));
    doc.require_all_consumed();
  });
  EXPECT_NE(e5.find("did you mean [sample]"), std::string::npos) << e5;

  const auto broken = write_file("broken.toml", "[sample\nratio = \n");
  EXPECT_NE(error_of([&] { io::TomlDocument doc(broken); }).find("not valid TOML"), std::string::npos);
  EXPECT_NE(error_of([&] { io::TomlDocument doc("/nonexistent/x.toml"); }).find("no such"),
            std::string::npos);
}

// A table of every floating-point field type, for the writer's round trip.
struct Doubles {
  double plain = 1.0;
  std::optional<double> optional = 1.0;
  std::vector<double> list{1.0, 1.0};
};
template <class Field>
void describe(Doubles& d, Field&& field) {
  field("plain", d.plain, "a double");
  field("optional", d.optional, "an optional double");
  field("list", d.list, "a list of doubles");
}

TEST(FieldValueText, NegativeZeroReadsBackNegative) {
  // −0.0 printed "-0" is the TOML integer 0, which reads back as +0.0: a scene written by
  // to_toml and loaded again differed in the sign (found by the scene_toml fuzzer).
  Doubles written;
  written.plain = -0.0;
  written.optional = -0.0;
  written.list = {0.0, -0.0};
  std::string text = "[doubles]\n";
  for (const auto& f : core::fields_of(written))
    text.append(f.key).append(" = ").append(core::field_value_text(f)).append("\n");
  Doubles read;
  io::TomlDocument doc(write_file("negative_zero.toml", text));
  doc.read("doubles", core::fields_of(read));
  doc.require_all_consumed();
  EXPECT_EQ(read.plain, 0.0) << text;
  EXPECT_TRUE(std::signbit(read.plain)) << text;
  ASSERT_TRUE(read.optional.has_value()) << text;
  EXPECT_EQ(*read.optional, 0.0) << text;
  EXPECT_TRUE(std::signbit(*read.optional)) << text;
  ASSERT_EQ(read.list.size(), 2u) << text;
  EXPECT_FALSE(std::signbit(read.list[0])) << text;  // +0.0 stays positive
  EXPECT_EQ(read.list[1], 0.0) << text;
  EXPECT_TRUE(std::signbit(read.list[1])) << text;
}

TEST(CommandLine, FlagsAssignFieldsAndUnknownOnesAreSuggested) {
  const char* argv[] = {"tool", "cmd", "--ratio", "0.25", "--count=9", "--json"};
  core::CommandLine cl(6, argv, 2);
  Sample s;
  EXPECT_TRUE(cl.take_switch("--json"));
  cl.apply(core::fields_of(s));
  cl.require_all_consumed({});
  EXPECT_EQ(s.ratio, 0.25);
  EXPECT_EQ(s.count, 9);

  const char* bad[] = {"tool", "cmd", "--rato", "0.25"};
  core::CommandLine cl2(4, bad, 2);
  cl2.apply(core::fields_of(s));
  const std::string e = error_of([&] { cl2.require_all_consumed({"--ratio", "--count"}); });
  EXPECT_NE(e.find("did you mean --ratio?"), std::string::npos) << e;

  const char* missing[] = {"tool", "cmd", "--ratio"};
  core::CommandLine cl3(3, missing, 2);
  EXPECT_NE(error_of([&] { cl3.apply(core::fields_of(s)); }).find("missing value"), std::string::npos);

  const char* garbage[] = {"tool", "cmd", "--positive", "1x"};
  core::CommandLine cl4(4, garbage, 2);
  const std::string e4 = error_of([&] { cl4.apply(core::fields_of(s)); });
  EXPECT_NE(e4.find("--positive = 1x: expected a finite number > 0"), std::string::npos) << e4;
}

TEST(EditDistance, CountsInsertionsDeletionsAndSubstitutions) {
  EXPECT_EQ(core::edit_distance("gamma", "gamma"), 0u);
  EXPECT_EQ(core::edit_distance("gama", "gamma"), 1u);
  EXPECT_EQ(core::edit_distance("U_mni", "U_min"), 2u);
  EXPECT_EQ(core::nearest_key("zzzzzz", {"ratio", "count"}), "");
}

}  // namespace
}  // namespace dilatancy
