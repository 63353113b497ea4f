// The backend options: every field is in the pipeline fingerprint and validated by its table.

#include <gtest/gtest.h>

#include "tests/common/options_testing.hpp"
#include "worker/backend/backend_options.hpp"

namespace galimo {
namespace {

TEST(BackendOptionsFingerprint, ChangesWithEveryField) {
  const std::string base = BackendOptionsFingerprint(BackendOptions{});
  EXPECT_EQ(base, BackendOptionsFingerprint(BackendOptions{}));
  int fields = 0;
  testing::ForEachPerturbedField<BackendOptions>(
      BackendOptions{}, [&](const std::string& field, const BackendOptions& changed) {
        ++fields;
        EXPECT_NE(BackendOptionsFingerprint(changed), base) << field;
      });
  EXPECT_EQ(fields, 17 + 6 + 12 + 18 + 4);  // prior, keyframes, landmarks, ba, run
}

TEST(BackendOptions, ValidationNamesTheNestedField) {
  BackendOptions options;
  std::string why;
  EXPECT_TRUE(options.IsValid(&why)) << why;
  options.keyframes.min_window_size = 20;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_EQ(why, "keyframes.min_window_size: must be <= max_window_size");
  options = BackendOptions{};
  options.prior.pnp_ransac_confidence = 1.0;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_EQ(why, "prior.pnp_ransac_confidence: must be in (0, 1) (is 1)");
}

}  // namespace
}  // namespace galimo
