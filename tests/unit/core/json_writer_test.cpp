#include <gtest/gtest.h>

#include <charconv>
#include <cstring>
#include <cmath>
#include <limits>
#include <random>

#include "dilatancy/core/json_writer.hpp"

namespace dilatancy::core {
namespace {

TEST(JsonWriter, DoublesReadBackToTheSameBits) {
  std::mt19937_64 rng(5);
  std::uniform_int_distribution<std::uint64_t> bits;
  for (int i = 0; i < 10000; ++i) {
    const std::uint64_t b = bits(rng);
    double v;
    std::memcpy(&v, &b, sizeof v);
    if (!std::isfinite(v)) continue;
    const std::string text = format_double(v);
    double back = 0;
    std::from_chars(text.data(), text.data() + text.size(), back);
    EXPECT_EQ(std::memcmp(&back, &v, sizeof v), 0) << text;
  }
}

TEST(JsonWriter, NonFiniteNumbersBecomeNullNeverNaN) {
  JsonWriter j;
  j.begin_object().field("a", std::nan("")).field("b", std::numeric_limits<double>::infinity());
  j.field("c", std::optional<double>{}).field("d", 1.5).end_object();
  EXPECT_EQ(j.str(), "{\"a\":null,\"b\":null,\"c\":null,\"d\":1.5}\n");
}

TEST(JsonWriter, NestedScopesAndEscapes) {
  JsonWriter j;
  j.begin_object().key("list").begin_array().value(1).value("x\"y\\z\n").begin_object().end_object();
  j.end_array().field("ok", true).end_object();
  EXPECT_EQ(j.str(), "{\"list\":[1,\"x\\\"y\\\\z\\n\",{}],\"ok\":true}\n");
}

}  // namespace
}  // namespace dilatancy::core
