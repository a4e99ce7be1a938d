#include "c3d_format.h"

#include <algorithm>
#include <cstdlib>
#include <cstring>

namespace mocap::reconstruct::c3d {
namespace {

// `name` is `base` or `base` followed by a number from 2 (LABELS2, ...).
bool IsContinued(std::string_view name, std::string_view base) {
  if (name.substr(0, base.size()) != base) return false;
  const std::string_view rest = name.substr(base.size());
  if (rest.empty()) return true;
  if (rest.front() == '0') return false;
  return std::all_of(rest.begin(), rest.end(), [](char c) { return c >= '0' && c <= '9'; });
}

}  // namespace

std::string_view ProcessorName(Processor p) {
  switch (p) {
    case Processor::kIntel:
      return "Intel";
    case Processor::kDec:
      return "DEC";
    case Processor::kMips:
      return "MIPS";
  }
  return "Intel";
}

float FloatFromBits(std::uint32_t bits) {
  float f;
  std::memcpy(&f, &bits, sizeof(f));
  return f;
}

std::uint32_t BitsFromFloat(float f) {
  std::uint32_t bits;
  std::memcpy(&bits, &f, sizeof(bits));
  return bits;
}

std::string Upper(std::string_view text) {
  std::string out(text);
  for (char& c : out) {
    if (c >= 'a' && c <= 'z') c = static_cast<char>(c - 'a' + 'A');
  }
  return out;
}

std::string Printable(std::string_view text) {
  std::string out;
  for (char c : text.substr(0, 40)) {
    const auto u = static_cast<unsigned char>(c);
    out += (u >= 0x20 && u < 0x7f) ? c : '?';
  }
  return out;
}

std::string_view TrimLabel(std::string_view s) {
  auto blank = [](char c) { return c == ' ' || c == '\0' || c == '\t' || c == '\r' || c == '\n'; };
  while (!s.empty() && blank(s.front())) s.remove_prefix(1);
  while (!s.empty() && blank(s.back())) s.remove_suffix(1);
  return s;
}

bool IsDerivedParameter(std::string_view group, std::string_view name) {
  if (group == "POINT") {
    return name == "USED" || name == "FRAMES" || name == "DATA_START" || name == "SCALE" ||
           name == "RATE" || name == "UNITS" || name == "X_SCREEN" || name == "Y_SCREEN" ||
           IsContinued(name, "LABELS");
  }
  if (group == "ANALOG") {
    return name == "USED" || name == "RATE" || name == "GEN_SCALE" || IsContinued(name, "LABELS") ||
           IsContinued(name, "DESCRIPTIONS") || IsContinued(name, "UNITS") ||
           IsContinued(name, "SCALE") || IsContinued(name, "OFFSET");
  }
  if (group == "TRIAL") return name == "ACTUAL_START_FIELD" || name == "ACTUAL_END_FIELD";
  return group == "MANUFACTURER";  // names the writer, which is then us
}

Status CheckParameter(const C3dParameter& p) {
  const std::string key = p.group + ":" + p.name;
  if (p.group.empty() || p.name.empty() || p.group.size() > 127 || p.name.size() > 127) {
    return InvalidArgumentError("C3D parameter '" + Printable(key) +
                                "': names are 1 to 127 characters");
  }
  if (p.type != -1 && p.type != 1 && p.type != 2 && p.type != 4) {
    return InvalidArgumentError("C3D parameter " + Printable(key) + ": type " +
                                std::to_string(p.type) + " is not -1, 1, 2 or 4");
  }
  std::size_t count = 1;
  for (int d : p.dims) {
    if (d < 0 || d > 255) {
      return InvalidArgumentError("C3D parameter " + Printable(key) + ": a dimension is 0..255");
    }
    count *= static_cast<std::size_t>(d);
  }
  if (p.dims.size() > 7 || count * static_cast<std::size_t>(std::abs(p.type)) != p.data.size() ||
      p.data.size() + p.description.size() > 65000) {
    return InvalidArgumentError(
        "C3D parameter " + Printable(key) + ": " + std::to_string(p.data.size()) +
        " bytes of data do not match its type and dimensions (or its record is too large)");
  }
  return Status::Ok();
}

UnitScale ScaleFor(LengthUnit unit) {
  switch (unit) {
    case LengthUnit::kMetre:
      return {1.0, 1.0};
    case LengthUnit::kCentimetre:
      return {100.0, 0.01};
    case LengthUnit::kMillimetre:
      return {1000.0, 0.001};
    default:
      return {0.0, MetresPerUnit(unit)};
  }
}

}  // namespace mocap::reconstruct::c3d
