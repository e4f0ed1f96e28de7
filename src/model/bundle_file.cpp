// The model file on disk: written atomically, read through the strict reader, and the
// fingerprints (size, FNV-1a) of the files a model was trained from.
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "tandem/core/error.hpp"
#include "tandem/core/json_reader.hpp"
#include "tandem/model/bundle_json.hpp"

namespace tandem::model {
using nlohmann::json;

void save_bundle(const Bundle& b, const std::string& path) { write_model_json(bundle_to_json(b), path); }

Bundle load_bundle(const std::string& path) {
  const json j = read_json_file(path, "model file");
  return bundle_from_json(JsonReader(j, "model file", path));
}

void write_model_json(const json& j, const std::string& path) {
  const std::string text = j.dump(1) + "\n";
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary);
    require(static_cast<bool>(out), "cannot write '" + tmp + "'");
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    require(static_cast<bool>(out), "error while writing '" + tmp + "'");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  require(!ec, "cannot rename '" + tmp + "' to '" + path + "': " + ec.message());
}

InputFile describe_input(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  require(static_cast<bool>(in), "cannot read '" + path + "'");
  std::uint64_t h = 1469598103934665603ull, n = 0;
  char buf[65536];
  while (in) {
    in.read(buf, sizeof buf);
    const std::streamsize got = in.gcount();
    for (std::streamsize i = 0; i < got; ++i) {
      h ^= static_cast<unsigned char>(buf[i]);
      h *= 1099511628211ull;
    }
    n += static_cast<std::uint64_t>(got);
  }
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  return {path, n, hex};
}

}  // namespace tandem::model
