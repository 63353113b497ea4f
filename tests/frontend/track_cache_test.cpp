#include "worker/limo/track_cache.hpp"

#include <gtest/gtest.h>

#include "tests/common/options_testing.hpp"
#include "tests/frontend/test_util.hpp"
#include "worker/frontend/frontend_options.hpp"

namespace galimo {
namespace {

using testing::ReadBytes;
using testing::TempDir;
using testing::WriteBytes;

FrontendSequence Sample() {
  FrontendSequence t;
  t.sequence = "04";
  t.dataset_fingerprint = "00112233aabbccdd";
  t.intrinsics = {718.5, 718.25, 607.125, 185.0625};
  t.T_cam0_velo.translation() << 0.1, -0.2, 0.3;
  t.image_width = 1241;
  t.image_height = 376;
  t.has_labels = true;
  t.max_track_length = 77;
  t.frames.resize(3);
  for (int k = 0; k < 3; ++k) {
    t.frames[k].time_s = 0.1 * k + 1e-9;
    for (std::uint64_t id = k; id < 5 + k; ++id) {
      const auto kind = static_cast<DepthKind>(id % 3);
      t.frames[k].observations.push_back({id, 10.25f * id, 3.5f + k, kind == DepthKind::kNone ? 0.f : 7.75f,
                                          kind, static_cast<std::uint8_t>(id == 4 ? kNoLabel : id)});
    }
  }
  return t;
}

void ExpectEqual(const FrontendSequence& a, const FrontendSequence& b) {
  EXPECT_EQ(a.sequence, b.sequence);
  EXPECT_EQ(a.dataset_fingerprint, b.dataset_fingerprint);
  EXPECT_EQ(a.intrinsics.fx, b.intrinsics.fx);
  EXPECT_EQ(a.intrinsics.cy, b.intrinsics.cy);
  EXPECT_TRUE(a.T_cam0_velo.matrix() == b.T_cam0_velo.matrix());
  EXPECT_EQ(a.image_width, b.image_width);
  EXPECT_EQ(a.image_height, b.image_height);
  EXPECT_EQ(a.has_labels, b.has_labels);
  EXPECT_EQ(a.max_track_length, b.max_track_length);
  ASSERT_EQ(a.frames.size(), b.frames.size());
  for (std::size_t k = 0; k < a.frames.size(); ++k) {
    EXPECT_EQ(a.frames[k].time_s, b.frames[k].time_s);
    ASSERT_EQ(a.frames[k].observations.size(), b.frames[k].observations.size());
    for (std::size_t i = 0; i < a.frames[k].observations.size(); ++i) {
      const TrackObservation& x = a.frames[k].observations[i];
      const TrackObservation& y = b.frames[k].observations[i];
      EXPECT_EQ(x.track_id, y.track_id);
      EXPECT_EQ(x.u, y.u);
      EXPECT_EQ(x.v, y.v);
      EXPECT_EQ(x.depth_m, y.depth_m);
      EXPECT_EQ(x.depth_kind, y.depth_kind);
      EXPECT_EQ(x.label, y.label);
    }
  }
}

TEST(TrackCache, RoundTripIsExactAndWritesAreByteIdentical) {
  TempDir dir("cache-roundtrip");
  const auto file = dir.path() / "sub" / "a.tracks";
  ASSERT_TRUE(WriteTrackCache(file, Sample(), "opts").ok());
  StatusOr<FrontendSequence> read = ReadTrackCache(file, "00112233aabbccdd", "opts");
  ASSERT_TRUE(read.ok()) << read.message();
  ExpectEqual(Sample(), *read);
  const std::string first = ReadBytes(file);
  ASSERT_TRUE(WriteTrackCache(file, Sample(), "opts").ok());
  EXPECT_EQ(first, ReadBytes(file));
  // Only the cache itself is left (the temporary file was renamed).
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(file.parent_path())) {
    (void)entry;
    ++files;
  }
  EXPECT_EQ(files, 1);
}

TEST(TrackCache, StaleFingerprintsAreErrors) {
  TempDir dir("cache-stale");
  const auto file = dir.path() / "a.tracks";
  ASSERT_TRUE(WriteTrackCache(file, Sample(), "opts").ok());
  StatusOr<FrontendSequence> other_data = ReadTrackCache(file, "ffffffffffffffff", "opts");
  ASSERT_FALSE(other_data.ok());
  EXPECT_NE(other_data.message().find("stale: dataset"), std::string::npos) << other_data.message();
  StatusOr<FrontendSequence> other_options = ReadTrackCache(file, "00112233aabbccdd", "other");
  ASSERT_FALSE(other_options.ok());
  EXPECT_NE(other_options.message().find("stale: options"), std::string::npos);
  EXPECT_NE(other_options.message().find(file.string()), std::string::npos);
}

TEST(TrackCache, TruncatedOrCorruptFilesAreErrors) {
  TempDir dir("cache-corrupt");
  const auto file = dir.path() / "a.tracks";
  ASSERT_TRUE(WriteTrackCache(file, Sample(), "opts").ok());
  const std::string bytes = ReadBytes(file);
  for (const std::size_t keep : {std::size_t(0), std::size_t(5), std::size_t(40), bytes.size() / 2,
                                 bytes.size() - 1}) {
    WriteBytes(file, bytes.substr(0, keep));
    EXPECT_FALSE(ReadTrackCache(file, "00112233aabbccdd", "opts").ok()) << keep;
  }
  // One flipped bit anywhere in the frames or header.
  for (const std::size_t at : {std::size_t(20), bytes.size() / 2, bytes.size() - 12}) {
    std::string corrupt = bytes;
    corrupt[at] ^= 0x10;
    WriteBytes(file, corrupt);
    StatusOr<FrontendSequence> read = ReadTrackCache(file, "00112233aabbccdd", "opts");
    EXPECT_FALSE(read.ok()) << at;
  }
  WriteBytes(file, bytes + "x");
  EXPECT_FALSE(ReadTrackCache(file, "00112233aabbccdd", "opts").ok());
  EXPECT_FALSE(ReadTrackCache(dir.path() / "missing.tracks", "00112233aabbccdd", "opts").ok());
}

TEST(FrontendOptionsFingerprint, ChangesWithEveryField) {
  const std::string base = FrontendOptionsFingerprint(FrontendOptions{});
  EXPECT_EQ(base.size(), 16u);
  EXPECT_EQ(base, FrontendOptionsFingerprint(FrontendOptions{}));
  int fields = 0;
  testing::ForEachPerturbedField<FrontendOptions>(
      FrontendOptions{}, [&](const std::string& field, const FrontendOptions& changed) {
        ++fields;
        EXPECT_NE(FrontendOptionsFingerprint(changed), base) << field;
      });
  EXPECT_EQ(fields, 17 + 3 + 21);  // tracker, labels, depth
  FrontendOptions labels;
  labels.labels.dilated_labels.pop_back();
  EXPECT_NE(FrontendOptionsFingerprint(labels), base);
}

}  // namespace
}  // namespace galimo
