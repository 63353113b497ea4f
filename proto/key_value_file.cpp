#include "proto/key_value_file.hpp"

namespace galimo::wire {

Status FileError(const std::filesystem::path& file, const std::string& what) {
  return Status::Error(file.string() + ": " + what);
}

Status ReadKeyValueLines(std::istream& in, const std::filesystem::path& file, const std::string& noun,
                         const std::function<bool(const std::string& key, const std::string& value)>& take) {
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (line.empty() || line[0] == '#') continue;
    const std::size_t eq = line.find('=');
    const std::string where = "line " + std::to_string(number) + ": ";
    if (eq == std::string::npos) return FileError(file, where + "expected key=value");
    const std::string key = line.substr(0, eq);
    if (!take(key, line.substr(eq + 1))) return FileError(file, where + "unknown " + noun + " '" + key + "'");
  }
  return Status::Ok();
}

}  // namespace galimo::wire
