// The options mechanism (common/options.hpp) and the one FNV-1a digest (common/hash.hpp).

#include <gtest/gtest.h>

#include "common/hash.hpp"
#include "common/options.hpp"
#include "tests/common/options_testing.hpp"

namespace galimo {
namespace {

enum class Mode { kA, kB };

struct InnerOptions {
  int count = 3;       // [1, 10]
  double scale = 0.5;  // (0, 1)
  static constexpr auto Fields() {
    using O = InnerOptions;
    return std::tuple{options::Field{"count", &O::count, options::Closed(1, 10)},
                      options::Field{"scale", &O::scale, options::Open(0, 1)}};
  }
};

struct OuterOptions {
  InnerOptions inner;
  bool flag = true;
  Mode mode = Mode::kA;
  std::uint64_t seed = 0xFFFFFFFFFFFFFFFFULL;
  double lo_m = 1.0;
  double hi_m = 2.0;
  std::vector<std::uint8_t> ids = {1, 2};
  static constexpr auto Fields() {
    using O = OuterOptions;
    using options::Field;
    return std::tuple{Field{"inner", &O::inner}, Field{"flag", &O::flag}, Field{"mode", &O::mode},
                      Field{"seed", &O::seed},   Field{"lo_m", &O::lo_m, options::AtLeast(0)},
                      Field{"hi_m", &O::hi_m},   Field{"ids", &O::ids}};
  }
  void CheckRelations(options::Check& check) const {
    check.Require(hi_m > lo_m, "hi_m", "must be > lo_m");
  }
};

TEST(Options, RangesDescribeThemselves) {
  EXPECT_EQ(options::AtLeast(4).Describe(), "must be >= 4");
  EXPECT_EQ(options::Above(0).Describe(), "must be > 0");
  EXPECT_EQ(options::Closed(0, 1).Describe(), "must be in [0, 1]");
  EXPECT_EQ(options::Open(0, 90).Describe(), "must be in (0, 90)");
  EXPECT_EQ(options::RightOpen(0, 1).Describe(), "must be in [0, 1)");
  EXPECT_TRUE(options::LeftOpen(0, 100).Contains(100));
  EXPECT_FALSE(options::LeftOpen(0, 100).Contains(0));
  EXPECT_FALSE(options::kAny.Contains(std::nan("")));
}

TEST(Options, CheckNamesEveryBadFieldWithItsPathInOneStyle) {
  OuterOptions o;
  EXPECT_TRUE(options::Validate(o, nullptr));
  o.inner.count = 0;
  o.inner.scale = 1.0;
  o.lo_m = 3.0;
  options::Check check;
  check.Fields(o);
  ASSERT_EQ(check.problems().size(), 3u);
  EXPECT_EQ(check.problems()[0], "inner.count: must be in [1, 10] (is 0)");
  EXPECT_EQ(check.problems()[1], "inner.scale: must be in (0, 1) (is 1)");
  EXPECT_EQ(check.problems()[2], "hi_m: must be > lo_m");
  std::string why;
  EXPECT_FALSE(options::Validate(o, &why));
  EXPECT_EQ(why, "inner.count: must be in [1, 10] (is 0)");
  options::Check nested = options::Check().Nested("job");
  nested.Fields(o);
  EXPECT_EQ(nested.problems()[0], "job.inner.count: must be in [1, 10] (is 0)");
}

TEST(Options, FingerprintIsExactAndChangesWithEveryField) {
  const OuterOptions base;
  const std::string fingerprint = options::Fingerprint(base);
  EXPECT_EQ(fingerprint, options::Fingerprint(OuterOptions{}));
  EXPECT_NE(fingerprint.find("seed=18446744073709551615;"), std::string::npos) << fingerprint;
  EXPECT_NE(fingerprint.find("inner.count=3;"), std::string::npos) << fingerprint;
  int fields = 0;
  testing::ForEachPerturbedField<OuterOptions>(
      base, [&](const std::string& field, const OuterOptions& changed) {
        ++fields;
        EXPECT_NE(options::Fingerprint(changed), fingerprint) << field;
      });
  EXPECT_EQ(fields, 8);
  OuterOptions last_bit;
  last_bit.hi_m = std::nextafter(2.0, 3.0);
  EXPECT_NE(options::Fingerprint(last_bit), fingerprint);
}

// The reference values of FNV-1a 64 (offset basis 14695981039346656037, prime 1099511628211).
TEST(Fnv1a64, MatchesTheReferenceVectors) {
  EXPECT_EQ(Fnv1a64::kOffsetBasis, 0xcbf29ce484222325ULL);
  EXPECT_EQ(Fnv1a(""), 0xcbf29ce484222325ULL);
  EXPECT_EQ(Fnv1a("a"), 0xaf63dc4c8601ec8cULL);
  EXPECT_EQ(Fnv1aHex("foobar"), "85944171f73967e8");
  EXPECT_EQ(Fnv1a64().Add("foo").Add("bar").value(), Fnv1a("foobar"));
}

}  // namespace
}  // namespace galimo
