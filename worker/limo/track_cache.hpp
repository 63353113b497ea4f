#pragma once
// The per-sequence frontend cache file (glue). Binary, little-endian, versioned:
//   "GLMTRACK" | u32 format version | dataset fingerprint | options fingerprint | sequence name |
//   intrinsics, T_cam0_velo, image size, has_labels, max_track_length, u64 frame count |
// per frame: time, count, observations (id u64, u f32, v f32, depth f32, kind u8, label u8) | u64
// checksum of all bytes
//   before it.
// Written atomically (temporary file in the same directory + rename), so a reader never sees a
// half-written cache.

#include <filesystem>
#include <string>

#include "common/status.hpp"
#include "worker/frontend/frontend_options.hpp"
#include "worker/frontend/tracks.hpp"

namespace galimo {

inline constexpr std::uint32_t kTrackCacheVersion = 1;

// Writes `tracks` (whose dataset_fingerprint is stored) with the options fingerprint.
Status WriteTrackCache(const std::filesystem::path& file, const FrontendSequence& tracks,
                       const std::string& options_fingerprint);

// Reads a cache; an error (never a silently used cache) when the file is missing, truncated,
// corrupt (checksum), of another format version, or stale (either fingerprint differs).
StatusOr<FrontendSequence> ReadTrackCache(const std::filesystem::path& file,
                                          const std::string& expected_dataset_fingerprint,
                                          const std::string& expected_options_fingerprint);

}  // namespace galimo
