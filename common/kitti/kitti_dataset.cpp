#include "common/kitti/kitti_dataset.hpp"

#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <sstream>
#include <string_view>
#include <system_error>
#include <thread>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "common/hash.hpp"

namespace galimo {
namespace fs = std::filesystem;

namespace {

// ---------------------------------------------------------------------------------------------
// Text files: whole-file reads, line splitting, locale-independent number parsing and printing.

Status FileError(const fs::path& file, const std::string& what) {
  return Status::Error(file.string() + ": " + what);
}

Status LineError(const fs::path& file, int line, const std::string& what) {
  return Status::Error(file.string() + ":" + std::to_string(line) + ": " + what);
}

StatusOr<std::string> ReadWholeFile(const fs::path& file) {
  std::error_code ec;
  if (!fs::exists(file, ec)) return FileError(file, "missing file");
  if (!fs::is_regular_file(file, ec)) return FileError(file, "not a regular file");
  std::ifstream in(file, std::ios::binary);
  if (!in) return FileError(file, "cannot open for reading");
  std::ostringstream contents;
  contents << in.rdbuf();
  if (in.bad()) return FileError(file, "read error");
  return contents.str();
}

// Lines without their terminator ("\n" or "\r\n"); trailing blank lines are dropped, so a file
// with or without a final newline gives the same lines.
std::vector<std::string_view> SplitLines(std::string_view text) {
  std::vector<std::string_view> lines;
  std::size_t begin = 0;
  while (begin < text.size()) {
    std::size_t end = text.find('\n', begin);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(begin, end - begin);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    lines.push_back(line);
    begin = end + 1;
  }
  const auto is_blank = [](std::string_view l) {
    return l.find_first_not_of(" \t") == std::string_view::npos;
  };
  while (!lines.empty() && is_blank(lines.back())) lines.pop_back();
  return lines;
}

// Parses whitespace-separated finite numbers. On failure `why` names the offending token.
bool ParseNumbers(std::string_view text, std::vector<double>* numbers, std::string* why) {
  numbers->clear();
  std::size_t pos = 0;
  while (true) {
    pos = text.find_first_not_of(" \t", pos);
    if (pos == std::string_view::npos) return true;
    std::size_t end = text.find_first_of(" \t", pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view token = text.substr(pos, end - pos);
    std::string_view digits = token;
    if (digits.size() > 1 && digits.front() == '+') digits.remove_prefix(1);  // from_chars: no '+'
    double value = 0.0;
    const auto [ptr, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
    if (ec != std::errc() || ptr != digits.data() + digits.size()) {
      *why = "'" + std::string(token) + "' is not a number";
      return false;
    }
    if (!std::isfinite(value)) {
      *why = "'" + std::string(token) + "' is not finite";
      return false;
    }
    numbers->push_back(value);
    pos = end;
  }
}

// 17 significant digits (max_digits10) in scientific notation: a write/read round trip is exact.
void AppendNumber(double value, std::string* out) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value,
                                    std::chars_format::scientific,
                                    std::numeric_limits<double>::max_digits10 - 1);
  out->append(buffer, result.ptr);
}

void AppendNumbers(const double* values, int count, std::string* out) {
  for (int i = 0; i < count; ++i) {
    if (i > 0) out->push_back(' ');
    AppendNumber(values[i], out);
  }
}

// Writes `contents` to a temporary file next to `file` and renames it over `file`.
Status WriteFileAtomically(const fs::path& file, std::string_view contents) {
  std::error_code ec;
  if (file.has_parent_path()) fs::create_directories(file.parent_path(), ec);
  if (ec) return FileError(file.parent_path(), "cannot create directory: " + ec.message());
  const std::size_t thread_tag = std::hash<std::thread::id>{}(std::this_thread::get_id()) % 100000;
  fs::path temp = file;
  temp += ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(thread_tag);
  {
    std::ofstream out(temp, std::ios::binary | std::ios::trunc);
    if (!out) return FileError(temp, "cannot open for writing");
    out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
    out.close();
    if (!out) {
      fs::remove(temp, ec);
      return FileError(temp, "write error");
    }
  }
  fs::rename(temp, file, ec);
  if (ec) {
    fs::remove(temp, ec);
    return FileError(file, "cannot rename the temporary file into place");
  }
  return Status::Ok();
}

Eigen::Isometry3d PoseFromRowMajor(const double* values) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.matrix().topRows<3>() = Eigen::Map<const Eigen::Matrix<double, 3, 4, Eigen::RowMajor>>(values);
  return pose;
}

void AppendRowMajor(const Eigen::Matrix<double, 3, 4>& m, std::string* out) {
  const Eigen::Matrix<double, 3, 4, Eigen::RowMajor> row_major = m;
  AppendNumbers(row_major.data(), 12, out);
}

// Tr must be a rigid transform for Isometry3d to be meaningful.
bool IsRotation(const Eigen::Matrix3d& R) {
  return (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-4 &&
         R.determinant() > 0.0;
}

// ---------------------------------------------------------------------------------------------
// Parsers of the text files (file names only for the messages).

StatusOr<KittiCalibration> ParseCalibration(const fs::path& file, std::string_view text) {
  static const std::map<std::string, int> kKeys = {
      {"P0", 12}, {"P1", 12}, {"P2", 12}, {"P3", 12}, {"Tr", 12}, {"R0_rect", 9}};
  std::map<std::string, std::vector<double>> found;
  const std::vector<std::string_view> lines = SplitLines(text);
  std::vector<double> numbers;
  std::string why;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const int line = static_cast<int>(i) + 1;
    const std::size_t colon = lines[i].find(':');
    if (colon == std::string_view::npos) return LineError(file, line, "expected 'KEY: numbers'");
    const std::string key(lines[i].substr(0, colon));
    const auto spec = kKeys.find(key);
    if (spec == kKeys.end()) return LineError(file, line, "unknown key '" + key + "'");
    if (found.count(key)) return LineError(file, line, "key '" + key + "' given twice");
    if (!ParseNumbers(lines[i].substr(colon + 1), &numbers, &why)) return LineError(file, line, why);
    if (static_cast<int>(numbers.size()) != spec->second) {
      return LineError(file, line, key + " needs " + std::to_string(spec->second) +
                                       " numbers, found " + std::to_string(numbers.size()));
    }
    found[key] = numbers;
  }
  KittiCalibration calibration;
  for (const char* key : {"P0", "P1", "P2", "P3", "Tr"}) {
    if (!found.count(key)) return FileError(file, std::string("missing key '") + key + "'");
  }
  for (int c = 0; c < 4; ++c) {
    calibration.P[c] = Eigen::Map<const Eigen::Matrix<double, 3, 4, Eigen::RowMajor>>(
        found["P" + std::to_string(c)].data());
  }
  calibration.T_cam0_velo = PoseFromRowMajor(found["Tr"].data());
  if (!IsRotation(calibration.T_cam0_velo.linear())) {
    return FileError(file, "Tr: the 3x3 part is not a rotation");
  }
  return calibration;
}

StatusOr<std::vector<double>> ParseTimes(const fs::path& file, std::string_view text) {
  const std::vector<std::string_view> lines = SplitLines(text);
  std::vector<double> times_s;
  times_s.reserve(lines.size());
  std::vector<double> numbers;
  std::string why;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const int line = static_cast<int>(i) + 1;
    if (!ParseNumbers(lines[i], &numbers, &why)) return LineError(file, line, why);
    if (numbers.size() != 1) {
      return LineError(file, line, "expected 1 number, found " + std::to_string(numbers.size()));
    }
    if (!times_s.empty() && numbers[0] < times_s.back()) {
      return LineError(file, line, "time goes backwards");
    }
    times_s.push_back(numbers[0]);
  }
  return times_s;
}

StatusOr<Trajectory> ParsePoses(const fs::path& file, std::string_view text) {
  const std::vector<std::string_view> lines = SplitLines(text);
  Trajectory poses;
  poses.reserve(lines.size());
  std::vector<double> numbers;
  std::string why;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const int line = static_cast<int>(i) + 1;
    if (!ParseNumbers(lines[i], &numbers, &why)) return LineError(file, line, why);
    if (numbers.size() != 12) {
      return LineError(file, line, "expected 12 numbers, found " + std::to_string(numbers.size()));
    }
    poses.push_back(PoseFromRowMajor(numbers.data()));
  }
  return poses;
}

// ---------------------------------------------------------------------------------------------
// Folder listing and the fingerprint.

struct FrameFile {
  std::string name;     // e.g. "000012.png"
  std::uintmax_t size;  // bytes
};

// Every `extension` file of `dir`, sorted; names must be %06d<extension> consecutive from 0.
StatusOr<std::vector<FrameFile>> ListFrameFiles(const fs::path& dir, const std::string& extension) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return FileError(dir, "missing directory");
  std::vector<FrameFile> files;
  for (const fs::directory_entry& entry : fs::directory_iterator(dir, ec)) {
    if (entry.path().extension() != extension) continue;
    const std::uintmax_t size = entry.file_size(ec);
    if (ec) return FileError(entry.path(), "not a readable regular file");
    files.push_back({entry.path().filename().string(), size});
  }
  if (ec) return FileError(dir, "cannot list: " + ec.message());
  std::sort(files.begin(), files.end(),
            [](const FrameFile& a, const FrameFile& b) { return a.name < b.name; });
  for (std::size_t i = 0; i < files.size(); ++i) {
    const std::string expected = FrameFileStem(static_cast<int>(i)) + extension;
    if (files[i].name != expected) {
      return FileError(dir / files[i].name, "unexpected name, frame " + std::to_string(i) +
                                                " should be " + expected +
                                                " (names are %06d consecutive from 0)");
    }
  }
  return files;
}

// Everything Open learns from the files of a sequence (the small files are read once).
struct SequenceIndex {
  KittiCalibration calibration;
  std::vector<double> times_s;
  Trajectory ground_truth;
  bool has_ground_truth = false;
  std::map<std::string, std::vector<FrameFile>> folders;  // "image_0", "velodyne", ...
  std::string calib_bytes;
  std::string times_bytes;
  std::string poses_bytes;
};

std::string Fingerprint(const std::string& name, const SequenceIndex& index) {
  Fnv1a64 hash;
  hash.Add("galimo-kitti-fingerprint-v1\nsequence " + name + "\n");
  for (const auto& [folder, list] : index.folders) {  // std::map: folders in name order
    for (const FrameFile& f : list) hash.Add(folder + "/" + f.name + " " + std::to_string(f.size) + "\n");
  }
  hash.Add("calib.txt " + std::to_string(index.calib_bytes.size()) + "\n");
  hash.Add(index.calib_bytes);
  hash.Add("times.txt " + std::to_string(index.times_bytes.size()) + "\n");
  hash.Add(index.times_bytes);
  if (index.has_ground_truth) {
    hash.Add("poses " + std::to_string(index.poses_bytes.size()) + "\n");
    hash.Add(index.poses_bytes);
  } else {
    hash.Add("poses none\n");
  }
  return hash.Hex();
}

// calib.txt, times.txt and (when present) the ground-truth poses.
Status ReadSequenceText(const fs::path& dir, const fs::path& poses_file, SequenceIndex* index) {
  StatusOr<std::string> calib = ReadWholeFile(dir / "calib.txt");
  if (!calib.ok()) return calib.status();
  StatusOr<KittiCalibration> calibration = ParseCalibration(dir / "calib.txt", *calib);
  if (!calibration.ok()) return calibration.status();
  StatusOr<std::string> times = ReadWholeFile(dir / "times.txt");
  if (!times.ok()) return times.status();
  StatusOr<std::vector<double>> times_s = ParseTimes(dir / "times.txt", *times);
  if (!times_s.ok()) return times_s.status();
  index->calibration = *calibration;
  index->times_s = std::move(*times_s);
  index->calib_bytes = std::move(*calib);
  index->times_bytes = std::move(*times);
  std::error_code ec;
  index->has_ground_truth = fs::exists(poses_file, ec);
  if (!index->has_ground_truth) return Status::Ok();
  StatusOr<std::string> poses = ReadWholeFile(poses_file);
  if (!poses.ok()) return poses.status();
  StatusOr<Trajectory> ground_truth = ParsePoses(poses_file, *poses);
  if (!ground_truth.ok()) return ground_truth.status();
  index->ground_truth = std::move(*ground_truth);
  index->poses_bytes = std::move(*poses);
  return Status::Ok();
}

// image_0 and velodyne (required), labels_0 and depth_0 (when the folder exists).
Status ListFrameFolders(const fs::path& dir, SequenceIndex* index) {
  struct FolderSpec {
    const char* name;
    const char* extension;
    bool required;
  };
  static constexpr FolderSpec kFolders[] = {{"image_0", ".png", true},
                                            {"velodyne", ".bin", true},
                                            {"labels_0", ".png", false},
                                            {"depth_0", ".png", false}};
  for (const FolderSpec& folder : kFolders) {
    std::error_code ec;
    if (!folder.required && !fs::is_directory(dir / folder.name, ec)) continue;
    StatusOr<std::vector<FrameFile>> listed = ListFrameFiles(dir / folder.name, folder.extension);
    if (!listed.ok()) return listed.status();
    index->folders[folder.name] = std::move(*listed);
  }
  for (const FrameFile& scan : index->folders["velodyne"]) {  // cheap, so checked before any load
    if (scan.size % 16 != 0) {
      return FileError(dir / "velodyne" / scan.name,
                       "size " + std::to_string(scan.size) + " bytes is not a multiple of 16");
    }
  }
  return Status::Ok();
}

Status CheckFrameCounts(const fs::path& dir, const fs::path& poses_file, const SequenceIndex& index) {
  std::vector<std::pair<std::string, std::size_t>> counts = {
      {(dir / "times.txt").string() + " times", index.times_s.size()}};
  for (const auto& [folder, files] : index.folders) counts.emplace_back((dir / folder).string() + " files", files.size());
  if (index.has_ground_truth) counts.emplace_back(poses_file.string() + " poses", index.ground_truth.size());
  bool agree = true;
  for (const auto& c : counts) agree = agree && c.second == counts.front().second;
  if (agree && counts.front().second > 0) return Status::Ok();
  std::string message = agree ? "sequence has no frames:" : "frame counts disagree:";
  for (const auto& [what, n] : counts) message += " " + what + " " + std::to_string(n) + ";";
  message.pop_back();
  return FileError(dir, message);
}

// Width and height from a PNG's IHDR chunk (bytes 16..23, big-endian), without decoding it.
Status ReadPngSize(const fs::path& file, int* rows, int* cols) {
  std::ifstream in(file, std::ios::binary);
  unsigned char header[24] = {};
  if (!in.read(reinterpret_cast<char*>(header), sizeof(header))) {
    return FileError(file, "too short to be a PNG image");
  }
  static constexpr unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (!std::equal(kSignature, kSignature + 8, header) || std::string_view(
          reinterpret_cast<const char*>(header + 12), 4) != "IHDR") {
    return FileError(file, "not a PNG image");
  }
  const auto be32 = [&](int at) {
    return (int(header[at]) << 24) | (int(header[at + 1]) << 16) | (int(header[at + 2]) << 8) |
           int(header[at + 3]);
  };
  *cols = be32(16);
  *rows = be32(20);
  if (*cols <= 0 || *rows <= 0) return FileError(file, "PNG header gives an empty image");
  return Status::Ok();
}

StatusOr<cv::Mat> ReadImageFile(const fs::path& file, int frame, int flags) {
  cv::Mat image;
  try {
    image = cv::imread(file.string(), flags);
  } catch (const cv::Exception& e) {
    return FileError(file, "frame " + std::to_string(frame) + ": does not decode (" + e.what() + ")");
  }
  if (image.empty()) return FileError(file, "frame " + std::to_string(frame) + ": does not decode");
  return image;
}


Status CheckFrameIndex(const fs::path& dir, int frame, int num_frames) {
  if (frame >= 0 && frame < num_frames) return Status::Ok();
  return FileError(dir, "frame " + std::to_string(frame) + " out of range [0, " +
                            std::to_string(num_frames) + ")");
}

// An image of another size than frame 0's, or of the wrong pixel type, is an error.
Status CheckImage(const fs::path& file, int frame, const cv::Mat& image, int type, int rows, int cols) {
  if (image.type() != type) {
    return FileError(file, "frame " + std::to_string(frame) + ": pixel type " +
                               cv::typeToString(image.type()) + ", expected " + cv::typeToString(type));
  }
  if (image.rows != rows || image.cols != cols) {
    return FileError(file, "frame " + std::to_string(frame) + ": size " + std::to_string(image.cols) +
                               "x" + std::to_string(image.rows) + " differs from frame 0's " +
                               std::to_string(cols) + "x" + std::to_string(rows));
  }
  return Status::Ok();
}

}  // namespace

// -----------------------------------------------------------------------------------------------
// Calibration, times, poses, scans.


StatusOr<KittiCalibration> ReadCalibration(const fs::path& file) {
  StatusOr<std::string> text = ReadWholeFile(file);
  if (!text.ok()) return text.status();
  return ParseCalibration(file, *text);
}

Status WriteCalibration(const fs::path& file, const KittiCalibration& calibration) {
  std::string text;
  for (int c = 0; c < 4; ++c) {
    text += 'P';
    text += std::to_string(c);
    text += ": ";
    AppendRowMajor(calibration.P[c], &text);
    text += '\n';
  }
  text += "Tr: ";
  AppendRowMajor(calibration.T_cam0_velo.matrix().topRows<3>(), &text);
  text += '\n';
  return WriteFileAtomically(file, text);
}

StatusOr<std::vector<double>> ReadTimes(const fs::path& file) {
  StatusOr<std::string> text = ReadWholeFile(file);
  if (!text.ok()) return text.status();
  return ParseTimes(file, *text);
}

Status WriteTimes(const fs::path& file, const std::vector<double>& times_s) {
  std::string text;
  for (const double t : times_s) {
    AppendNumber(t, &text);
    text += '\n';
  }
  return WriteFileAtomically(file, text);
}

StatusOr<Trajectory> ReadPoses(const fs::path& file) {
  StatusOr<std::string> text = ReadWholeFile(file);
  if (!text.ok()) return text.status();
  return ParsePoses(file, *text);
}

Status WritePoses(const fs::path& file, const Trajectory& poses) {
  std::string text;
  text.reserve(poses.size() * 12 * 25);
  for (std::size_t i = 0; i < poses.size(); ++i) {
    if (!poses[i].matrix().allFinite()) {
      return FileError(file, "pose " + std::to_string(i) + " is not finite, nothing written");
    }
    AppendRowMajor(poses[i].matrix().topRows<3>(), &text);
    text += '\n';
  }
  return WriteFileAtomically(file, text);
}

StatusOr<LidarScan> ReadScan(const fs::path& file) {
  static_assert(sizeof(LidarPoint) == 16, "KITTI .bin points are 4 packed float32");
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) return FileError(file, "missing file");
  const std::uintmax_t bytes = fs::file_size(file, ec);
  if (ec) return FileError(file, "cannot read the size");
  if (bytes % sizeof(LidarPoint) != 0) {
    return FileError(file, "size " + std::to_string(bytes) + " bytes is not a multiple of 16");
  }
  LidarScan scan(bytes / sizeof(LidarPoint));
  std::ifstream in(file, std::ios::binary);
  if (!in.read(reinterpret_cast<char*>(scan.data()), static_cast<std::streamsize>(bytes))) {
    return FileError(file, "read error");
  }
  for (std::size_t i = 0; i < scan.size(); ++i) {
    const LidarPoint& p = scan[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z) ||
        !std::isfinite(p.reflectance)) {
      return FileError(file, "point " + std::to_string(i) + " holds a non-finite number");
    }
  }
  return scan;
}

Status WriteScan(const fs::path& file, const LidarScan& scan) {
  for (std::size_t i = 0; i < scan.size(); ++i) {
    const LidarPoint& p = scan[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z) ||
        !std::isfinite(p.reflectance)) {
      return FileError(file, "point " + std::to_string(i) + " is not finite, nothing written");
    }
  }
  return WriteFileAtomically(
      file, std::string_view(reinterpret_cast<const char*>(scan.data()), scan.size() * sizeof(LidarPoint)));
}

std::string FrameFileStem(int frame) {
  char buffer[16];
  std::snprintf(buffer, sizeof(buffer), "%06d", frame);
  return buffer;
}

// -----------------------------------------------------------------------------------------------
// KittiSequence.

StatusOr<KittiSequence> KittiSequence::Open(const fs::path& root, const std::string& name) {
  KittiSequence sequence;
  sequence.root_ = root;
  sequence.name_ = name;
  const fs::path dir = sequence.directory();
  const fs::path poses_file = root / "poses" / (name + ".txt");
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return FileError(dir, "missing sequence directory");
  SequenceIndex index;
  if (Status s = ReadSequenceText(dir, poses_file, &index); !s.ok()) return s;
  if (Status s = ListFrameFolders(dir, &index); !s.ok()) return s;
  if (Status s = CheckFrameCounts(dir, poses_file, index); !s.ok()) return s;
  if (Status s = ReadPngSize(sequence.image_path(0), &sequence.image_rows_, &sequence.image_cols_);
      !s.ok()) {
    return s;
  }
  sequence.fingerprint_ = Fingerprint(name, index);
  sequence.calibration_ = index.calibration;
  sequence.times_ = std::move(index.times_s);
  sequence.ground_truth_ = std::move(index.ground_truth);
  sequence.has_labels_ = index.folders.count("labels_0") > 0;
  sequence.has_depth_ = index.folders.count("depth_0") > 0;
  return sequence;
}

fs::path KittiSequence::image_path(int frame) const {
  return directory() / "image_0" / (FrameFileStem(frame) + ".png");
}

fs::path KittiSequence::scan_path(int frame) const {
  return directory() / "velodyne" / (FrameFileStem(frame) + ".bin");
}

fs::path KittiSequence::label_path(int frame) const {
  return directory() / "labels_0" / (FrameFileStem(frame) + ".png");
}

fs::path KittiSequence::depth_path(int frame) const {
  return directory() / "depth_0" / (FrameFileStem(frame) + ".png");
}


// One PNG of the sequence: IMREAD_UNCHANGED and a type and size check rather than a silent
// conversion of a colour or 16-bit image. `present` is false when the folder does not exist.
StatusOr<cv::Mat> KittiSequence::LoadPng(const std::filesystem::path& file, int frame, int type,
                                         bool present) const {
  if (!present) return FileError(file.parent_path(), "missing directory");
  if (Status s = CheckFrameIndex(directory(), frame, num_frames()); !s.ok()) return s;
  StatusOr<cv::Mat> image = ReadImageFile(file, frame, cv::IMREAD_UNCHANGED);
  if (!image.ok()) return image.status();
  if (Status s = CheckImage(file, frame, *image, type, image_rows_, image_cols_); !s.ok()) return s;
  return image;
}

StatusOr<cv::Mat> KittiSequence::LoadImage(int frame) const {
  return LoadPng(image_path(frame), frame, CV_8UC1, true);
}

StatusOr<cv::Mat> KittiSequence::LoadLabels(int frame) const {
  return LoadPng(label_path(frame), frame, CV_8UC1, has_labels_);
}

StatusOr<cv::Mat> KittiSequence::LoadDepth(int frame) const {
  return LoadPng(depth_path(frame), frame, CV_16UC1, has_depth_);
}

StatusOr<LidarScan> KittiSequence::LoadScan(int frame) const {
  if (Status s = CheckFrameIndex(directory(), frame, num_frames()); !s.ok()) return s;
  StatusOr<LidarScan> scan = ReadScan(scan_path(frame));
  if (!scan.ok()) return Status::Error(scan.message() + " (frame " + std::to_string(frame) + ")");
  return scan;
}

}  // namespace galimo
