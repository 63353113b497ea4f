#include "worker/service/worker_dataset.hpp"

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "common/hash.hpp"
#include "common/kitti/kitti_dataset.hpp"

namespace galimo {
namespace {

StatusOr<WorkerDataset> LoadVirtual(const std::string& name, const std::string& list) {
  WorkerDataset dataset{name, "", true, {}};
  std::stringstream items(list);
  std::string item;
  while (std::getline(items, item, ',')) {
    const std::size_t eq = item.find('=');
    int frames = 0;
    try {
      frames = eq == std::string::npos ? 0 : std::stoi(item.substr(eq + 1));
    } catch (const std::exception&) {
    }
    if (eq == 0 || frames < 1) {
      return Status::Error("--dataset " + name + ": virtual sequence '" + item +
                           "' must read SEQ=FRAMES with FRAMES >= 1");
    }
    const std::string sequence = item.substr(0, eq);
    dataset.sequences.push_back({sequence, "virtual-" + Fnv1aHex(sequence + "=" + std::to_string(frames)), frames});
  }
  if (dataset.sequences.empty()) return Status::Error("--dataset " + name + ": no sequences");
  return dataset;
}

StatusOr<WorkerDataset> LoadKitti(const std::string& name, const std::filesystem::path& root) {
  WorkerDataset dataset{name, root.string(), false, {}};
  std::error_code ec;
  std::vector<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator(root / "sequences", ec)) {
    if (entry.is_directory()) names.push_back(entry.path().filename().string());
  }
  if (ec) return Status::Error("--dataset " + name + ": " + (root / "sequences").string() + ": " + ec.message());
  std::sort(names.begin(), names.end());
  for (const std::string& sequence : names) {
    StatusOr<KittiSequence> opened = KittiSequence::Open(root, sequence);
    if (!opened.ok()) {
      return Status::Error("--dataset " + name + ": sequence " + sequence + ": " + opened.message());
    }
    dataset.sequences.push_back({sequence, opened->fingerprint(), opened->num_frames()});
  }
  if (dataset.sequences.empty()) {
    return Status::Error("--dataset " + name + ": no sequences under " + (root / "sequences").string());
  }
  return dataset;
}

}  // namespace

const WorkerSequence* WorkerDataset::Find(const std::string& sequence) const {
  for (const WorkerSequence& s : sequences) {
    if (s.name == sequence) return &s;
  }
  return nullptr;
}

StatusOr<WorkerDataset> LoadWorkerDataset(const std::string& argument) {
  const std::size_t eq = argument.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == argument.size()) {
    return Status::Error("--dataset '" + argument + "': expected NAME=DIR or NAME=virtual:SEQ=FRAMES,...");
  }
  const std::string name = argument.substr(0, eq);
  const std::string value = argument.substr(eq + 1);
  constexpr std::string_view kVirtual = "virtual:";
  if (value.rfind(kVirtual, 0) == 0) return LoadVirtual(name, value.substr(kVirtual.size()));
  return LoadKitti(name, value);
}

}  // namespace galimo
