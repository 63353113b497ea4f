#include "tests/architecture/architecture_check.hpp"

#include <regex>
#include <sstream>

namespace galimo::architecture {
namespace {

std::vector<std::string> Split(const std::string& text, char separator) {
  std::vector<std::string> parts;
  std::stringstream stream(text);
  std::string part;
  while (std::getline(stream, part, separator)) {
    if (!part.empty()) parts.push_back(part);
  }
  return parts;
}

bool StartsWith(const std::string& text, const std::string& prefix) {
  return text.compare(0, prefix.size(), prefix) == 0;
}

std::string Join(const std::string& folder, const std::string& file) {
  return folder.empty() ? file : folder + "/" + file;
}

// Headers that pure code must not include: files, sockets, serialisation, logging, clocks,
// process-wide randomness (docs/design.md, "Pure and glue").
const std::vector<std::string>& ForbiddenInPure() {
  static const std::vector<std::string> kForbidden = {
      "fstream", "filesystem", "iostream", "chrono", "ctime", "random", "spdlog/", "zmq",
      "yaml-cpp/", "sqlite3.h", "google/protobuf/", "nlohmann/", "CLI/", "glog/"};
  return kForbidden;
}

struct Include {
  std::string path;
  bool quoted = false;
};

std::vector<Include> IncludesOf(const std::string& text) {
  static const std::regex kInclude(R"(^\s*#\s*include\s*([<"])([^>"]+)[>"])");
  std::vector<Include> includes;
  std::stringstream lines(text);
  std::string line;
  while (std::getline(lines, line)) {
    std::smatch match;
    if (std::regex_search(line, match, kInclude)) includes.push_back({match[2], match[1] == "\""});
  }
  return includes;
}

// The layer of a folder: the longest key of `layers` that is the folder or a parent of it.
std::optional<std::string> LayerOf(const std::string& folder,
                                   const std::map<std::string, Layer>& layers) {
  std::optional<std::string> best;
  for (const auto& [name, layer] : layers) {
    if ((folder == name || StartsWith(folder, name + "/")) &&
        (!best || name.size() > best->size())) {
      best = name;
    }
  }
  return best;
}

class Checker {
 public:
  Checker(const std::vector<Target>& targets, const std::map<std::string, Layer>& layers,
          const FileReader& read)
      : targets_(targets), layers_(layers), read_(read) {
    for (const Target& target : targets_) {
      for (const std::string& file : target.files) owner_[Join(target.folder, file)] = &target;
    }
  }

  void CheckOwnership(const std::vector<std::string>& all_sources) {
    for (const std::string& file : all_sources) {
      // Test helpers (fixtures, utilities) are headers of the tests layer without a target.
      if (StartsWith(file, "tests/") && file.size() > 4 && file.substr(file.size() - 4) == ".hpp") {
        continue;
      }
      if (!owner_.count(file)) Report(file, "belongs to no CMake target");
    }
  }

  void CheckTarget(const Target& target) {
    const bool is_test = StartsWith(target.folder, "tests/") || target.folder == "tests";
    const std::optional<std::string> layer = LayerOf(target.folder, layers_);
    if (!is_test && !layer) {
      Report(target.folder, "folder of target " + target.name + " has no layer in docs/design.md");
      return;
    }
    for (const std::string& file : target.files) {
      const std::string path = Join(target.folder, file);
      if (file.find(".pb.") != std::string::npos) continue;  // generated
      const std::optional<std::string> text = read_(path);
      if (!text) {
        Report(path, "listed by target " + target.name + " but not found");
        continue;
      }
      for (const Include& include : IncludesOf(*text)) {
        if (include.quoted) {
          CheckQuoted(target, is_test ? std::nullopt : layer, path, include.path);
        } else if (!is_test && layers_.at(*layer).pure) {
          CheckPure(path, include.path);
        }
      }
    }
  }

  std::vector<std::string> TakeViolations() { return std::move(violations_); }

 private:
  void CheckQuoted(const Target& target, const std::optional<std::string>& layer,
                   const std::string& path, const std::string& header) {
    auto owner = owner_.find(header);
    if (owner == owner_.end()) {
      if (StartsWith(header, "tests/") && StartsWith(target.folder, "tests")) return;  // helper
      Report(path, "includes \"" + header + "\", which no target owns (a stale path?)");
      return;
    }
    const Target& to = *owner->second;
    if (to.name == target.name) return;
    if (layer) {
      const std::optional<std::string> to_layer = LayerOf(to.folder, layers_);
      if (!to_layer || (*to_layer != *layer && !layers_.at(*layer).may_include.count(*to_layer))) {
        Report(path, "includes \"" + header + "\": layer " + *layer + " may not use " +
                         to_layer.value_or(to.folder) + " (docs/design.md, \"Layers\")");
      }
    }
    if (!target.deps.count(to.name)) {
      Report(path, "includes \"" + header + "\" of " + to.name + ", but target " + target.name +
                       " does not name " + to.name + " in its CMake DEPS");
    }
  }

  void CheckPure(const std::string& path, const std::string& header) {
    for (const std::string& forbidden : ForbiddenInPure()) {
      if (StartsWith(header, forbidden)) {
        Report(path, "pure code includes <" + header + "> (no files, sockets, serialisation, "
                     "logging or clocks in pure code: docs/design.md)");
      }
    }
  }

  void Report(const std::string& where, const std::string& what) {
    violations_.push_back(where + ": " + what);
  }

  const std::vector<Target>& targets_;
  const std::map<std::string, Layer>& layers_;
  const FileReader& read_;
  std::map<std::string, const Target*> owner_;
  std::vector<std::string> violations_;
};

}  // namespace

std::vector<Target> ParseManifest(const std::string& text) {
  std::vector<Target> targets;
  for (const std::string& line : Split(text, '\n')) {
    std::vector<std::string> fields;
    std::stringstream stream(line);
    std::string field;
    while (std::getline(stream, field, '|')) fields.push_back(field);
    fields.resize(4);
    Target target{fields[0], fields[1], Split(fields[2], ','), {}};
    for (const std::string& dep : Split(fields[3], ',')) target.deps.insert(dep);
    targets.push_back(std::move(target));
  }
  return targets;
}

const std::map<std::string, Layer>& Layers() {
  // docs/design.md, "Layers": common <- proto <- coordinator, worker; synth -> common; cli -> all.
  static const std::map<std::string, Layer> kLayers = {
      {"common", {{}, true}},
      {"common/params", {{"common"}, true}},
      {"common/metrics", {{"common"}, true}},
      {"common/evaluation", {{"common", "common/params"}, true}},
      {"common/kitti", {{"common"}, false}},
      {"common/realism", {{"common"}, true}},
      {"proto", {{"common", "common/params", "common/evaluation"}, false}},
      {"synth", {{"common"}, true}},
      {"synth/io", {{"common", "common/kitti", "synth"}, false}},
      {"coordinator/ga", {{"common", "common/params"}, true}},
      {"coordinator/service",
       {{"common", "common/params", "common/evaluation", "common/metrics", "proto",
         "coordinator/ga"},
        false}},
      {"worker/frontend", {{"common"}, true}},
      {"worker/backend", {{"common", "common/params", "worker/frontend"}, true}},
      {"worker/limo",
       {{"common", "common/params", "common/evaluation", "common/kitti", "common/metrics",
         "worker/frontend", "worker/backend"},
        false}},
      {"worker/service",
       {{"common", "common/params", "common/evaluation", "common/kitti", "proto", "worker/limo"},
        false}},
      {"cli/report", {{"common", "common/params", "common/metrics"}, false}},
      {"cli",
       {{"common", "common/params", "common/metrics", "common/evaluation", "common/kitti",
         "common/realism", "proto", "synth", "synth/io", "coordinator/ga", "coordinator/service", "worker/frontend",
         "worker/backend", "worker/limo", "worker/service", "cli/report"},
        false}},
  };
  return kLayers;
}

std::vector<std::string> CheckArchitecture(const std::vector<Target>& targets,
                                           const std::map<std::string, Layer>& layers,
                                           const std::vector<std::string>& all_sources,
                                           const FileReader& read) {
  Checker checker(targets, layers, read);
  checker.CheckOwnership(all_sources);
  for (const Target& target : targets) checker.CheckTarget(target);
  return checker.TakeViolations();
}

}  // namespace galimo::architecture
