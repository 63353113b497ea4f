#include "worker/limo/track_cache.hpp"

#include <bit>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <system_error>
#include <type_traits>

#include <unistd.h>

namespace galimo {
namespace {

static_assert(std::endian::native == std::endian::little, "the cache format is little-endian");

constexpr char kMagic[8] = {'G', 'L', 'M', 'T', 'R', 'A', 'C', 'K'};
constexpr std::size_t kObservationBytes = 8 + 4 + 4 + 4 + 1 + 1;

// Word-wise checksum (any change of one 8-byte word changes it: xor and odd multiply are
// bijective); fast enough for a 50 MB cache.
std::uint64_t Checksum(const char* data, std::size_t size) {
  std::uint64_t h = 0x9E3779B97F4A7C15ULL ^ size;
  std::size_t i = 0;
  for (; i + 8 <= size; i += 8) {
    std::uint64_t word;
    std::memcpy(&word, data + i, 8);
    h = (h ^ word) * 0x100000001b3ULL;
    h ^= h >> 29;
  }
  for (; i < size; ++i) h = (h ^ static_cast<unsigned char>(data[i])) * 0x100000001b3ULL;
  return h;
}

class ByteWriter {
 public:
  template <class T>
  void Put(const T& value) {
    static_assert(std::is_trivially_copyable_v<T>);
    bytes_.append(reinterpret_cast<const char*>(&value), sizeof(T));
  }
  void PutString(const std::string& s) {
    Put(static_cast<std::uint32_t>(s.size()));
    bytes_.append(s);
  }
  std::string& bytes() { return bytes_; }

 private:
  std::string bytes_;
};

class ByteReader {
 public:
  ByteReader(const char* data, std::size_t size) : data_(data), size_(size) {}
  template <class T>
  bool Get(T* value) {
    if (size_ - at_ < sizeof(T)) return false;
    std::memcpy(value, data_ + at_, sizeof(T));
    at_ += sizeof(T);
    return true;
  }
  bool GetString(std::string* s) {
    std::uint32_t n = 0;
    if (!Get(&n) || size_ - at_ < n) return false;
    s->assign(data_ + at_, n);
    at_ += n;
    return true;
  }
  const char* Take(std::size_t n) {
    if (size_ - at_ < n) return nullptr;
    const char* p = data_ + at_;
    at_ += n;
    return p;
  }
  std::size_t remaining() const { return size_ - at_; }

 private:
  const char* data_;
  std::size_t size_;
  std::size_t at_ = 0;
};

void PutHeader(ByteWriter& w, const FrontendSequence& t, const std::string& options_fingerprint) {
  w.bytes().append(kMagic, sizeof(kMagic));
  w.Put(kTrackCacheVersion);
  w.PutString(t.dataset_fingerprint);
  w.PutString(options_fingerprint);
  w.PutString(t.sequence);
  for (const double x : {t.intrinsics.fx, t.intrinsics.fy, t.intrinsics.cx, t.intrinsics.cy}) w.Put(x);
  const Eigen::Matrix<double, 3, 4> T = t.T_cam0_velo.matrix().topRows<3>();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) w.Put(T(r, c));
  }
  w.Put(static_cast<std::int32_t>(t.image_width));
  w.Put(static_cast<std::int32_t>(t.image_height));
  w.Put(static_cast<std::uint8_t>(t.has_labels));
  w.Put(static_cast<std::int32_t>(t.max_track_length));
  w.Put(static_cast<std::uint64_t>(t.frames.size()));
}

void PutFrames(ByteWriter& w, const FrontendSequence& t) {
  for (const FrameTracks& frame : t.frames) {
    w.Put(frame.time_s);
    w.Put(static_cast<std::uint64_t>(frame.observations.size()));
    for (const TrackObservation& o : frame.observations) {
      w.Put(o.track_id);
      w.Put(o.u);
      w.Put(o.v);
      w.Put(o.depth_m);
      w.Put(static_cast<std::uint8_t>(o.depth_kind));
      w.Put(o.label);
    }
  }
}

Status WriteAll(const std::filesystem::path& file, const std::string& bytes) {
  std::FILE* out = std::fopen(file.c_str(), "wb");
  if (out == nullptr) return Status::Error(file.string() + ": cannot create: " + std::strerror(errno));
  const bool written = std::fwrite(bytes.data(), 1, bytes.size(), out) == bytes.size() &&
                       std::fflush(out) == 0 && ::fsync(fileno(out)) == 0;
  const bool closed = std::fclose(out) == 0;
  if (!written || !closed) {
    std::error_code ignored;
    std::filesystem::remove(file, ignored);
    return Status::Error(file.string() + ": write failed: " + std::strerror(errno));
  }
  return Status::Ok();
}

StatusOr<std::string> ReadAll(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return Status::Error(file.string() + ": cannot open");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  in.seekg(0, std::ios::beg);
  std::string bytes(static_cast<std::size_t>(std::max<std::streamoff>(size, 0)), '\0');
  if (size < 0 || !in.read(bytes.data(), size)) return Status::Error(file.string() + ": read failed");
  return bytes;
}

Status ReadHeader(ByteReader& r, const std::string& name, FrontendSequence* t,
                  std::string* options_fingerprint) {
  const char* magic = r.Take(sizeof(kMagic));
  if (magic == nullptr || std::memcmp(magic, kMagic, sizeof(kMagic)) != 0) {
    return Status::Error(name + ": not a galimo track cache (bad magic)");
  }
  std::uint32_t version = 0;
  if (!r.Get(&version)) return Status::Error(name + ": truncated header");
  if (version != kTrackCacheVersion) {
    return Status::Error(name + ": format version " + std::to_string(version) + ", expected " +
                         std::to_string(kTrackCacheVersion));
  }
  double k[4];
  double T[12];
  std::int32_t width = 0, height = 0, max_length = 0;
  std::uint8_t has_labels = 0;
  bool ok = r.GetString(&t->dataset_fingerprint) && r.GetString(options_fingerprint) &&
            r.GetString(&t->sequence);
  for (double& x : k) ok = ok && r.Get(&x);
  for (double& x : T) ok = ok && r.Get(&x);
  ok = ok && r.Get(&width) && r.Get(&height) && r.Get(&has_labels) && r.Get(&max_length);
  if (!ok) return Status::Error(name + ": truncated header");
  t->intrinsics = {k[0], k[1], k[2], k[3]};
  t->T_cam0_velo.matrix().topRows<3>() = Eigen::Map<Eigen::Matrix<double, 3, 4, Eigen::RowMajor>>(T);
  t->image_width = width;
  t->image_height = height;
  t->has_labels = has_labels != 0;
  t->max_track_length = max_length;
  return Status::Ok();
}

Status ReadFrames(ByteReader& r, const std::string& name, FrontendSequence* t) {
  std::uint64_t num_frames = 0;
  if (!r.Get(&num_frames) || num_frames > r.remaining() / 16) {
    return Status::Error(name + ": truncated (frame count)");
  }
  t->frames.resize(num_frames);
  for (std::uint64_t f = 0; f < num_frames; ++f) {
    FrameTracks& frame = t->frames[f];
    std::uint64_t count = 0;
    if (!r.Get(&frame.time_s) || !r.Get(&count) || count > r.remaining() / kObservationBytes) {
      return Status::Error(name + ": truncated at frame " + std::to_string(f));
    }
    const char* p = r.Take(count * kObservationBytes);
    frame.observations.resize(count);
    for (TrackObservation& o : frame.observations) {
      std::memcpy(&o.track_id, p, 8);
      std::memcpy(&o.u, p + 8, 4);
      std::memcpy(&o.v, p + 12, 4);
      std::memcpy(&o.depth_m, p + 16, 4);
      const std::uint8_t kind = static_cast<std::uint8_t>(p[20]);
      if (kind > static_cast<std::uint8_t>(DepthKind::kGround)) {
        return Status::Error(name + ": bad depth kind at frame " + std::to_string(f));
      }
      o.depth_kind = static_cast<DepthKind>(kind);
      o.label = static_cast<std::uint8_t>(p[21]);
      p += kObservationBytes;
    }
  }
  return Status::Ok();
}

}  // namespace

Status WriteTrackCache(const std::filesystem::path& file, const FrontendSequence& tracks,
                       const std::string& options_fingerprint) {
  ByteWriter w;
  PutHeader(w, tracks, options_fingerprint);
  PutFrames(w, tracks);
  w.Put(Checksum(w.bytes().data(), w.bytes().size()));
  std::error_code error;
  if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path(), error);
  const std::filesystem::path temporary =
      file.string() + ".tmp." + std::to_string(::getpid());
  if (Status status = WriteAll(temporary, w.bytes()); !status.ok()) return status;
  std::filesystem::rename(temporary, file, error);
  if (error) {
    std::filesystem::remove(temporary, error);
    return Status::Error(file.string() + ": rename failed: " + error.message());
  }
  return Status::Ok();
}

StatusOr<FrontendSequence> ReadTrackCache(const std::filesystem::path& file,
                                          const std::string& expected_dataset_fingerprint,
                                          const std::string& expected_options_fingerprint) {
  const std::string name = file.string();
  StatusOr<std::string> bytes = ReadAll(file);
  if (!bytes.ok()) return bytes.status();
  if (bytes->size() < sizeof(kMagic) + 8) return Status::Error(name + ": truncated");
  const std::size_t body = bytes->size() - 8;
  std::uint64_t stored = 0;
  std::memcpy(&stored, bytes->data() + body, 8);
  ByteReader r(bytes->data(), body);
  FrontendSequence tracks;
  std::string options_fingerprint;
  if (Status s = ReadHeader(r, name, &tracks, &options_fingerprint); !s.ok()) return s;
  if (stored != Checksum(bytes->data(), body)) {
    return Status::Error(name + ": checksum mismatch (truncated or corrupt)");
  }
  if (tracks.dataset_fingerprint != expected_dataset_fingerprint) {
    return Status::Error(name + ": stale: dataset fingerprint " + tracks.dataset_fingerprint +
                         ", expected " + expected_dataset_fingerprint);
  }
  if (options_fingerprint != expected_options_fingerprint) {
    return Status::Error(name + ": stale: options fingerprint " + options_fingerprint +
                         ", expected " + expected_options_fingerprint);
  }
  if (Status s = ReadFrames(r, name, &tracks); !s.ok()) return s;
  if (r.remaining() != 0) return Status::Error(name + ": trailing bytes after the last frame");
  return tracks;
}

}  // namespace galimo
