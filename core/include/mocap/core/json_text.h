// The one way a JSON document becomes text. nlohmann::json refuses (throws,
// and so aborted the CLI) on strings that are not UTF-8; outside strings
// (file names, marker and joint names, camera ids) often are not. Here every
// string, keys included, is made valid first, and the caller learns how many
// were changed so that it can say so.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace mocap {

struct JsonText {
  std::string text;          // the document, with a final newline
  int repaired_strings = 0;  // strings (keys or values) whose bytes were not UTF-8
};

// `document` as text (indent spaces per level; -1: one line). Bytes that are
// not UTF-8 are written as "\xNN" (see ToValidUtf8).
JsonText DumpJson(const nlohmann::json& document, int indent = 2);

// `document` with every string made valid UTF-8; adds to `*repaired_strings`.
nlohmann::json WithValidUtf8(const nlohmann::json& document, int* repaired_strings);

// The sentence to print when strings were repaired ("" when none were).
std::string RepairedStringsNote(int repaired_strings);

}  // namespace mocap
