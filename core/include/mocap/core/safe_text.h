// Making outside text safe to show: strings from files, devices and
// command lines can hold control bytes (ESC sequences that repaint a
// terminal, BEL, newlines that forge log lines) and bytes that are not
// UTF-8 (Latin-1 file names, binary labels). Every string that reaches a
// terminal or a JSON document goes through one of these.
#pragma once

#include <string>
#include <string_view>

namespace mocap {

// `text` with every control byte (C0, DEL) written as "\xNN", except the
// ones listed in `keep` (e.g. "\n\t" for a whole message whose line
// structure is ours). Other bytes are unchanged.
std::string EscapeControlBytes(std::string_view text, std::string_view keep = {});

// True when `text` is well-formed UTF-8 (no overlong forms, surrogates or
// code points past U+10FFFF).
bool IsValidUtf8(std::string_view text);

// `text` as valid UTF-8: each byte that is not part of a well-formed
// sequence is written as the four characters "\xNN", so distinct inputs stay
// distinct and the original bytes can be read back by a person. Adds the
// number of bytes replaced to `*replaced_bytes` when it is given.
std::string ToValidUtf8(std::string_view text, int* replaced_bytes = nullptr);

}  // namespace mocap
