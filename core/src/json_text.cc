#include "mocap/core/json_text.h"

#include "mocap/core/safe_text.h"

namespace mocap {
namespace {

std::string Repaired(const std::string& text, int* repaired_strings) {
  int bytes = 0;
  std::string valid = ToValidUtf8(text, &bytes);
  if (bytes > 0) ++*repaired_strings;
  return valid;
}

}  // namespace

nlohmann::json WithValidUtf8(const nlohmann::json& document, int* repaired_strings) {
  switch (document.type()) {
    case nlohmann::json::value_t::string:
      return Repaired(document.get_ref<const std::string&>(), repaired_strings);
    case nlohmann::json::value_t::array: {
      nlohmann::json out = nlohmann::json::array();
      for (const auto& item : document) out.push_back(WithValidUtf8(item, repaired_strings));
      return out;
    }
    case nlohmann::json::value_t::object: {
      nlohmann::json out = nlohmann::json::object();
      for (const auto& [key, value] : document.items()) {
        out[Repaired(key, repaired_strings)] = WithValidUtf8(value, repaired_strings);
      }
      return out;
    }
    default:
      return document;
  }
}

JsonText DumpJson(const nlohmann::json& document, int indent) {
  JsonText result;
  const nlohmann::json valid = WithValidUtf8(document, &result.repaired_strings);
  // Everything is valid now; `replace` only guards against a bug here
  // turning into an abort.
  result.text = valid.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
  return result;
}

std::string RepairedStringsNote(int repaired_strings) {
  if (repaired_strings == 0) return "";
  return std::to_string(repaired_strings) + (repaired_strings == 1 ? " string" : " strings") +
         " in the JSON held bytes that are not UTF-8; each such byte is written as \\xNN";
}

}  // namespace mocap
