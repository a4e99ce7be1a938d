// Fuzzes the JSON policy (mocap/core/json_text.h) the way the --json
// summaries use it: names from outside (joint names of a BVH, marker names
// of a TRC, or raw bytes as file names, keys and values) go into a document,
// and the text must always be produced, parse back as JSON, and keep every
// string that was valid UTF-8 unchanged. Byte 0 picks where the names come
// from: 0 BVH joints, 1 TRC markers, else the bytes themselves.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "mocap/core/bvh.h"
#include "mocap/core/json_text.h"
#include "mocap/core/safe_text.h"
#include "mocap/reconstruct/marker_files.h"

namespace {

std::vector<std::string> Names(std::uint8_t source, std::string_view text) {
  std::vector<std::string> names;
  if (source == 0) {
    auto loaded = mocap::ParseBvh(text, "fuzz.bvh");
    if (loaded.ok()) {
      const mocap::Skeleton& skeleton = loaded->motion.skeleton();
      for (int i = 0; i < skeleton.size(); ++i) names.push_back(skeleton.segment(mocap::SegmentIndex(i)).name);
      names.insert(names.end(), loaded->warnings.begin(), loaded->warnings.end());
    }
  } else if (source == 1) {
    auto loaded = mocap::reconstruct::ParseTrc(text, "fuzz.trc");
    if (loaded.ok()) {
      names = loaded->trajectories.marker_names;
      names.insert(names.end(), loaded->warnings.begin(), loaded->warnings.end());
    }
  }
  // The bytes themselves, cut at NUL bytes into several names.
  std::size_t start = 0;
  for (std::size_t i = 0; i <= text.size() && names.size() < 64; ++i) {
    if (i == text.size() || text[i] == '\0') {
      names.emplace_back(text.substr(start, i - start));
      start = i + 1;
    }
  }
  return names;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::string_view text(reinterpret_cast<const char*>(data) + 1, size - 1);
  const std::vector<std::string> names = Names(data[0], text);
  nlohmann::json document;
  document["file"] = names.empty() ? std::string() : names.front();
  document["names"] = names;
  for (const std::string& name : names) document["by_name"][name] = name.size();
  const mocap::JsonText json = mocap::DumpJson(document);
  const nlohmann::json back = nlohmann::json::parse(json.text, nullptr, /*allow_exceptions=*/false);
  if (back.is_discarded()) std::abort();
  int expected_repairs = 0;
  for (std::size_t i = 0; i < names.size(); ++i) {
    const std::string& name = names[i];
    const std::string& read = back["names"][i].get_ref<const std::string&>();
    if (mocap::IsValidUtf8(name)) {
      if (read != name) std::abort();  // valid text is never changed
    } else {
      ++expected_repairs;
      if (!mocap::IsValidUtf8(read) || read != mocap::ToValidUtf8(name)) std::abort();
    }
  }
  if (json.repaired_strings < expected_repairs) std::abort();
  return 0;
}
