// C3D reading and writing (https://www.c3d.org, "The C3D File Format User
// Guide"). The reader takes what real files contain: three processor formats,
// float or scaled-integer samples, analog data interleaved with the points,
// frame counts that disagree between header and parameters, files cut short.
// The writer produces the plainest file that every reader accepts: Intel,
// float storage, points, analog channels given to it, and parameters
// carried over from a file read before.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <utility>
#include <vector>

#include "mocap/reconstruct/marker_files.h"

namespace mocap::reconstruct {
namespace {

constexpr std::size_t kBlockBytes = 512;
constexpr std::uint8_t kParameterKey = 0x50;
// Processor type byte of the parameter section (83 + 1..3).
constexpr int kIntelByte = 84;
constexpr int kDecByte = 85;
constexpr int kMipsByte = 86;
// The header's frame numbers are 16-bit; this value means "look elsewhere".
constexpr std::int64_t kHeaderFrameLimit = 65535;
// Labels per POINT:LABELS, LABELS2, ... parameter (a dimension is one byte).
constexpr int kLabelsPerParameter = 255;
// float holds every integer up to 2^24 exactly; POINT:FRAMES as a float is
// exact only up to there (TRIAL:ACTUAL_*_FIELD carries 32 bits).
constexpr std::int64_t kFloatExactLimit = std::int64_t{1} << 24;
// POINT:USED and ANALOG:USED are 16-bit words (read unsigned).
constexpr std::int64_t kMaxCount = 65535;

enum class Processor { kIntel, kDec, kMips };

std::string_view ProcessorName(Processor p) {
  switch (p) {
    case Processor::kIntel: return "Intel";
    case Processor::kDec: return "DEC";
    case Processor::kMips: return "MIPS";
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

// A VAX F-float: word 0 (stored little-endian) holds sign, 8-bit exponent
// (bias 128) and the top 7 fraction bits; word 1 the low 16 fraction bits.
// The value is 0.1fff... (binary) * 2^(e-128) = (1 + f/2^23) * 2^(e-129);
// exponent 0 is zero (or, with the sign set, a "reserved operand").
float DecToFloat(const unsigned char* b) {
  const std::uint32_t word0 = static_cast<std::uint32_t>(b[0]) | static_cast<std::uint32_t>(b[1]) << 8;
  const std::uint32_t word1 = static_cast<std::uint32_t>(b[2]) | static_cast<std::uint32_t>(b[3]) << 8;
  const std::uint32_t bits = word0 << 16 | word1;
  const int exponent = static_cast<int>((bits >> 23) & 0xffu);
  const bool negative = (bits >> 31) != 0;
  if (exponent == 0) {
    return negative ? std::numeric_limits<float>::quiet_NaN() : 0.0f;
  }
  const double fraction = 1.0 + static_cast<double>(bits & 0x7fffffu) / 8388608.0;
  const double value = std::ldexp(fraction, exponent - 129);
  return static_cast<float>(negative ? -value : value);
}

// Numbers as one processor stores them.
class Codec {
 public:
  explicit Codec(Processor processor) : processor_(processor) {}
  Processor processor() const { return processor_; }

  std::uint16_t U16(const unsigned char* b) const {
    if (processor_ == Processor::kMips) {
      return static_cast<std::uint16_t>(b[0] << 8 | b[1]);
    }
    return static_cast<std::uint16_t>(b[0] | b[1] << 8);
  }
  std::int16_t I16(const unsigned char* b) const { return static_cast<std::int16_t>(U16(b)); }
  float F32(const unsigned char* b) const {
    switch (processor_) {
      case Processor::kIntel:
        return FloatFromBits(static_cast<std::uint32_t>(b[0]) | static_cast<std::uint32_t>(b[1]) << 8 |
                             static_cast<std::uint32_t>(b[2]) << 16 |
                             static_cast<std::uint32_t>(b[3]) << 24);
      case Processor::kMips:
        return FloatFromBits(static_cast<std::uint32_t>(b[3]) | static_cast<std::uint32_t>(b[2]) << 8 |
                             static_cast<std::uint32_t>(b[1]) << 16 |
                             static_cast<std::uint32_t>(b[0]) << 24);
      case Processor::kDec: return DecToFloat(b);
    }
    return 0.0f;
  }

 private:
  Processor processor_;
};

std::string Upper(std::string_view text) {
  std::string out(text);
  for (char& c : out) {
    if (c >= 'a' && c <= 'z') c = static_cast<char>(c - 'a' + 'A');
  }
  return out;
}

// Printable form of a name read from a damaged file.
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

// `name` is `base` or `base` followed by a number from 2 (LABELS2, ...).
bool IsContinued(std::string_view name, std::string_view base) {
  if (name.substr(0, base.size()) != base) return false;
  const std::string_view rest = name.substr(base.size());
  if (rest.empty()) return true;
  if (rest.front() == '0') return false;
  return std::all_of(rest.begin(), rest.end(), [](char c) { return c >= '0' && c <= '9'; });
}

// Parameters the writer derives from the trajectories and analog channels,
// so neither kept by the reader nor written from C3dWriteOptions::parameters.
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

// The units C3D files use, with the exact power of ten where there is one so
// that mm -> m divides by 1000 (correctly rounded) instead of multiplying by
// an inexact 0.001.
struct UnitScale {
  double units_per_metre = 0.0;  // > 0: a power of ten
  double metres_per_unit = 1.0;
  double ToMetres(double v) const { return units_per_metre > 0 ? v / units_per_metre : v * metres_per_unit; }
  double FromMetres(double v) const { return units_per_metre > 0 ? v * units_per_metre : v / metres_per_unit; }
};

UnitScale ScaleFor(LengthUnit unit) {
  switch (unit) {
    case LengthUnit::kMetre: return {1.0, 1.0};
    case LengthUnit::kCentimetre: return {100.0, 0.01};
    case LengthUnit::kMillimetre: return {1000.0, 0.001};
    default: return {0.0, MetresPerUnit(unit)};
  }
}

// OK when the writer can write `p` (type, dimensions, sizes).
Status CheckParameter(const C3dParameter& p);

struct Parameter {
  std::string group;  // upper case
  std::string name;   // upper case
  int type = 0;       // -1 char, 1 byte, 2 int16, 4 float
  std::vector<int> dims;
  std::size_t record_offset = 0;  // byte offset of the record in the file
  std::size_t data_offset = 0;
  std::size_t count = 1;  // elements (product of dims; 1 for a scalar)
  std::string description;
  std::string Key() const { return group + ":" + name; }
};

class C3dReader {
 public:
  C3dReader(std::string_view bytes, std::string_view file_name)
      : bytes_(reinterpret_cast<const unsigned char*>(bytes.data())),
        size_(bytes.size()),
        file_(file_name) {}

  Result<LoadedMarkers> Read();

 private:
  Status Error(std::size_t byte, std::string_view what) const {
    return ParseError(file_, 0, "byte " + std::to_string(byte) + ": " + std::string(what));
  }
  Status ParamError(const Parameter& p, std::string_view what) const {
    return ParseError(file_, 0,
                      "parameter " + p.Key() + " (byte " + std::to_string(p.record_offset) +
                          "): " + std::string(what));
  }
  void Warn(std::string what) { warnings_.push_back(file_ + ": " + std::move(what)); }

  void ParseParameters(std::size_t start, std::size_t end);
  const Parameter* Find(std::string_view group, std::string_view name) const;
  std::optional<double> Number(const Parameter& p, std::size_t index) const;
  std::optional<double> Scalar(std::string_view group, std::string_view name) const;
  // A count stored as int16 read as unsigned (counts above 32767 occur), or
  // as a float or byte.
  std::optional<std::int64_t> Count(const Parameter& p, std::size_t index) const;
  std::optional<std::int64_t> CountParam(std::string_view group, std::string_view name) const;
  std::vector<std::string> Strings(const Parameter& p) const;
  std::optional<std::string> String(std::string_view group, std::string_view name) const;
  // `n` entries of base, base2, base3, ... in turn (LABELS past 255);
  // fewer if the parameters end first.
  std::vector<std::string> StringList(std::string_view group, std::string_view base,
                                      std::size_t n) const;
  std::vector<double> NumberList(std::string_view group, std::string_view base, std::size_t n,
                                 bool unsigned_words) const;
  // The analog channels of `frames` frames: `analog_words` words after the
  // `point_words` of each frame; false (with a warning) if ANALOG:USED does
  // not divide them into channels.
  bool ReadAnalog(std::int64_t frames, std::size_t data_offset, std::size_t frame_bytes,
                  std::size_t point_words, std::int64_t analog_words, bool is_float,
                  C3dAnalog* analog);
  // The parameters kept for the writer, file order, as Intel.
  std::vector<C3dParameter> KeptParameters();
  // TRIAL:ACTUAL_START_FIELD / END_FIELD: two 16-bit words, low word first.
  std::optional<std::int64_t> TrialField(std::string_view name) const;

  const unsigned char* bytes_;
  std::size_t size_;
  std::string file_;
  std::optional<Codec> codec_;
  std::map<std::string, Parameter> params_;
  std::vector<std::string> order_;  // keys of params_ in file order
  std::vector<std::string> warnings_;
};

void C3dReader::ParseParameters(std::size_t start, std::size_t end) {
  std::map<int, std::string> group_names;
  struct Pending {
    int group_id;
    Parameter p;
  };
  std::vector<Pending> pending;
  std::size_t pos = start + 4;
  while (pos + 2 <= end) {
    const int nchars = static_cast<std::int8_t>(bytes_[pos]);
    const int id = static_cast<std::int8_t>(bytes_[pos + 1]);
    if (nchars == 0 || id == 0) break;  // the end of the parameters
    const std::size_t name_length = static_cast<std::size_t>(std::abs(nchars));
    const std::size_t word = pos + 2 + name_length;
    if (word + 2 > end) {
      Warn("byte " + std::to_string(pos) + ": parameter section ends inside a record; rest ignored");
      break;
    }
    const std::string name =
        Upper(std::string_view(reinterpret_cast<const char*>(bytes_ + pos + 2), name_length));
    // Offset from this word to the next record. Read unsigned: a large
    // parameter (descriptions of many points) can need more than 32767.
    const std::uint16_t next = codec_->U16(bytes_ + word);
    const std::size_t record_end = (next == 0 || word + next > end) ? end : word + next;
    if (id < 0) {
      group_names.emplace(-id, name);
    } else {
      Parameter p;
      p.name = name;
      p.record_offset = pos;
      std::size_t q = word + 2;
      bool ok = q + 2 <= record_end;
      if (ok) {
        p.type = static_cast<std::int8_t>(bytes_[q]);
        const std::size_t ndims = bytes_[q + 1];
        q += 2;
        ok = q + ndims <= record_end;
        if (ok) {
          for (std::size_t d = 0; d < ndims; ++d) {
            p.dims.push_back(bytes_[q + d]);
            p.count *= bytes_[q + d];  // at most 255^255 would overflow: bounded below
            if (p.count > size_) {
              p.count = size_ + 1;  // certainly too large for the record
            }
          }
          q += ndims;
          p.data_offset = q;
        }
      }
      const bool known_type = p.type == -1 || p.type == 1 || p.type == 2 || p.type == 4;
      if (!ok) {
        Warn("byte " + std::to_string(pos) + ": parameter " + Printable(name) +
             " is cut short; ignored");
      } else if (!known_type) {
        Warn("byte " + std::to_string(pos) + ": parameter " + Printable(name) + " has type " +
             std::to_string(p.type) + " (not -1, 1, 2 or 4); ignored");
      } else if (p.count > (record_end - p.data_offset) / static_cast<std::size_t>(std::abs(p.type))) {
        Warn("byte " + std::to_string(pos) + ": parameter " + Printable(name) +
             "'s data runs past its record; ignored");
      } else {
        // The description follows the data: a length byte, then the text.
        const std::size_t d = p.data_offset + p.count * static_cast<std::size_t>(std::abs(p.type));
        if (d < record_end) {
          const std::size_t length = std::min<std::size_t>(bytes_[d], record_end - d - 1);
          p.description = std::string(reinterpret_cast<const char*>(bytes_ + d + 1), length);
        }
        pending.push_back({id, std::move(p)});
      }
    }
    if (next == 0) break;
    pos = word + next;
  }
  for (Pending& item : pending) {
    auto it = group_names.find(item.group_id);
    item.p.group = it != group_names.end() ? it->second : "#" + std::to_string(item.group_id);
    const std::string key = item.p.Key();
    if (!params_.emplace(key, std::move(item.p)).second) {
      Warn("parameter " + Printable(key) + " appears twice; the first is used");
    } else {
      order_.push_back(key);
    }
  }
}

const Parameter* C3dReader::Find(std::string_view group, std::string_view name) const {
  auto it = params_.find(std::string(group) + ":" + std::string(name));
  return it == params_.end() ? nullptr : &it->second;
}

std::optional<double> C3dReader::Number(const Parameter& p, std::size_t index) const {
  if (index >= p.count) return std::nullopt;
  const unsigned char* b = bytes_ + p.data_offset;
  switch (p.type) {
    case 1: return static_cast<double>(b[index]);
    case 2: return static_cast<double>(codec_->I16(b + 2 * index));
    case 4: return static_cast<double>(codec_->F32(b + 4 * index));
    default: return std::nullopt;
  }
}

std::optional<double> C3dReader::Scalar(std::string_view group, std::string_view name) const {
  const Parameter* p = Find(group, name);
  return p ? Number(*p, 0) : std::nullopt;
}

std::optional<std::int64_t> C3dReader::Count(const Parameter& p, std::size_t index) const {
  if (index >= p.count) return std::nullopt;
  const unsigned char* b = bytes_ + p.data_offset;
  if (p.type == 2) return codec_->U16(b + 2 * index);
  if (p.type == 1) return b[index];
  if (p.type == 4) {
    const double v = codec_->F32(b + 4 * index);
    if (!(v >= 0.0) || v > 2147483647.0 || v != std::floor(v)) return std::nullopt;
    return static_cast<std::int64_t>(v);
  }
  return std::nullopt;
}

std::optional<std::int64_t> C3dReader::CountParam(std::string_view group, std::string_view name) const {
  const Parameter* p = Find(group, name);
  return p ? Count(*p, 0) : std::nullopt;
}

std::vector<std::string> C3dReader::Strings(const Parameter& p) const {
  std::vector<std::string> out;
  if (p.type != -1) return out;
  const char* data = reinterpret_cast<const char*>(bytes_ + p.data_offset);
  if (p.dims.size() <= 1) {
    out.emplace_back(TrimLabel(std::string_view(data, p.count)));
    return out;
  }
  const std::size_t length = static_cast<std::size_t>(p.dims[0]);
  const std::size_t n = length == 0 ? 0 : p.count / length;
  for (std::size_t i = 0; i < n; ++i) {
    out.emplace_back(TrimLabel(std::string_view(data + i * length, length)));
  }
  return out;
}

std::optional<std::string> C3dReader::String(std::string_view group, std::string_view name) const {
  const Parameter* p = Find(group, name);
  if (!p || p->type != -1) return std::nullopt;
  std::vector<std::string> s = Strings(*p);
  if (s.empty()) return std::string();
  return s.front();
}

std::vector<std::string> C3dReader::StringList(std::string_view group, std::string_view base,
                                               std::size_t n) const {
  std::vector<std::string> out;
  for (int k = 1; out.size() < n; ++k) {
    const Parameter* p =
        Find(group, k == 1 ? std::string(base) : std::string(base) + std::to_string(k));
    if (!p || p->type != -1) break;
    for (std::string& s : Strings(*p)) {
      if (out.size() == n) break;
      out.push_back(std::move(s));
    }
  }
  return out;
}

std::vector<double> C3dReader::NumberList(std::string_view group, std::string_view base,
                                          std::size_t n, bool unsigned_words) const {
  std::vector<double> out;
  for (int k = 1; out.size() < n; ++k) {
    const Parameter* p =
        Find(group, k == 1 ? std::string(base) : std::string(base) + std::to_string(k));
    if (!p || p->type == -1 || p->count == 0) break;
    for (std::size_t i = 0; i < p->count && out.size() < n; ++i) {
      if (unsigned_words && p->type == 2) {
        out.push_back(static_cast<double>(codec_->U16(bytes_ + p->data_offset + 2 * i)));
      } else {
        out.push_back(Number(*p, i).value_or(0.0));
      }
    }
  }
  return out;
}

bool C3dReader::ReadAnalog(std::int64_t frames, std::size_t data_offset, std::size_t frame_bytes,
                           std::size_t point_words, std::int64_t analog_words, bool is_float,
                           C3dAnalog* analog) {
  const std::optional<std::int64_t> used = CountParam("ANALOG", "USED");
  if (!used || *used <= 0 || analog_words % *used != 0) {
    Warn(std::to_string(analog_words) +
         " analog samples per frame are not a whole number of samples of " +
         (used ? "the " + std::to_string(*used) + " channels of ANALOG:USED"
               : std::string("channels (no ANALOG:USED)")) +
         "; the analog data are read past, not kept");
    return false;
  }
  const auto channels = static_cast<std::size_t>(*used);
  analog->samples_per_frame = static_cast<int>(analog_words / *used);
  const std::optional<double> rate = Scalar("ANALOG", "RATE");
  analog->rate_hz = rate && std::isfinite(*rate) ? *rate : 0.0;
  const std::optional<double> gen_scale = Scalar("ANALOG", "GEN_SCALE");
  analog->gen_scale =
      gen_scale && std::isfinite(*gen_scale) ? static_cast<float>(*gen_scale) : 1.0f;
  const std::optional<std::string> format = String("ANALOG", "FORMAT");
  const bool unsigned_samples = format && Upper(TrimLabel(*format)) == "UNSIGNED";
  analog->labels = StringList("ANALOG", "LABELS", channels);
  analog->descriptions = StringList("ANALOG", "DESCRIPTIONS", channels);
  analog->units = StringList("ANALOG", "UNITS", channels);
  analog->labels.resize(channels);
  analog->descriptions.resize(channels);
  analog->units.resize(channels);
  const std::vector<double> scale = NumberList("ANALOG", "SCALE", channels, false);
  const std::vector<double> offset = NumberList("ANALOG", "OFFSET", channels, unsigned_samples);
  analog->scale.assign(channels, 1.0f);
  analog->offset.assign(channels, 0);
  for (std::size_t c = 0; c < scale.size(); ++c) analog->scale[c] = static_cast<float>(scale[c]);
  for (std::size_t c = 0; c < offset.size(); ++c) analog->offset[c] = static_cast<int>(offset[c]);
  const std::size_t words = static_cast<std::size_t>(analog_words);
  const std::size_t word_bytes = is_float ? 4 : 2;
  // At most two bytes of memory per byte of samples: bounded by the file.
  analog->raw.resize(static_cast<std::size_t>(frames) * words);
  for (std::size_t f = 0; f < static_cast<std::size_t>(frames); ++f) {
    const unsigned char* b = bytes_ + data_offset + f * frame_bytes + point_words * word_bytes;
    float* out = analog->raw.data() + f * words;
    for (std::size_t w = 0; w < words; ++w) {
      const unsigned char* word = b + w * word_bytes;
      out[w] = is_float           ? codec_->F32(word)
               : unsigned_samples ? static_cast<float>(codec_->U16(word))
                                  : static_cast<float>(codec_->I16(word));
    }
  }
  return true;
}

std::vector<C3dParameter> C3dReader::KeptParameters() {
  std::vector<C3dParameter> out;
  for (const std::string& key : order_) {
    const Parameter& p = params_.at(key);
    if (p.group.empty() || p.group.front() == '#' || IsDerivedParameter(p.group, p.name)) continue;
    C3dParameter kept;
    kept.group = p.group;
    kept.name = p.name;
    kept.type = p.type;
    kept.dims = p.dims;
    kept.description = p.description;
    const unsigned char* b = bytes_ + p.data_offset;
    for (std::size_t i = 0; i < p.count; ++i) {
      if (p.type == 2) {
        const std::uint16_t v = codec_->U16(b + 2 * i);
        kept.data += static_cast<char>(v & 0xff);
        kept.data += static_cast<char>(v >> 8);
      } else if (p.type == 4) {
        const std::uint32_t bits = BitsFromFloat(codec_->F32(b + 4 * i));
        for (int k = 0; k < 4; ++k) kept.data += static_cast<char>((bits >> (8 * k)) & 0xff);
      } else {
        kept.data += static_cast<char>(b[i]);
      }
    }
    if (const Status writable = CheckParameter(kept); !writable.ok()) {
      // Read past, but a C3D written from this file will not have it.
      warnings_.push_back(file_ + ": " + writable.message() + "; not kept");
      continue;
    }
    out.push_back(std::move(kept));
  }
  return out;
}

std::optional<std::int64_t> C3dReader::TrialField(std::string_view name) const {
  const Parameter* p = Find("TRIAL", name);
  if (!p || p->type != 2 || p->count < 2) return std::nullopt;
  const unsigned char* b = bytes_ + p->data_offset;
  return static_cast<std::int64_t>(codec_->U16(b)) | static_cast<std::int64_t>(codec_->U16(b + 2)) << 16;
}

Result<LoadedMarkers> C3dReader::Read() {
  if (size_ < kBlockBytes) {
    return Error(0, "file too short for a C3D header (" + std::to_string(size_) +
                        " bytes, a header is 512)");
  }
  if (bytes_[1] != kParameterKey) {
    char hex[8];
    std::snprintf(hex, sizeof(hex), "0x%02x", bytes_[1]);
    return Error(1, std::string("not a C3D file: key byte is ") + hex + ", not 0x50");
  }
  const std::size_t param_block = bytes_[0];
  if (param_block == 0) return Error(0, "parameter block number is 0 (blocks count from 1)");
  const std::size_t param_start = (param_block - 1) * kBlockBytes;
  if (param_start + 4 > size_) {
    return Error(0, "parameter section (block " + std::to_string(param_block) +
                        ") lies beyond the end of the file (" + std::to_string(size_) + " bytes)");
  }
  const int processor_byte = bytes_[param_start + 3];
  Processor processor;
  switch (processor_byte) {
    case kIntelByte: processor = Processor::kIntel; break;
    case kDecByte: processor = Processor::kDec; break;
    case kMipsByte: processor = Processor::kMips; break;
    default:
      return Error(param_start + 3, "unknown processor type " + std::to_string(processor_byte) +
                                        " (84 Intel, 85 DEC, 86 MIPS)");
  }
  codec_.emplace(processor);
  const Codec& codec = *codec_;
  auto word = [&](int n) { return codec.U16(bytes_ + 2 * (n - 1)); };  // 1-based header words
  const std::int64_t header_points = word(2);
  const std::int64_t header_analog_words = word(3);
  const std::int64_t header_first = word(4);
  const std::int64_t header_last = word(5);
  const double header_scale = codec.F32(bytes_ + 12);
  const std::int64_t header_data_block = word(9);
  const std::int64_t header_analog_per_frame = word(10);
  const double header_rate = codec.F32(bytes_ + 20);

  std::size_t param_end = size_;
  if (header_data_block > static_cast<std::int64_t>(param_block)) {
    param_end = std::min(size_, static_cast<std::size_t>(header_data_block - 1) * kBlockBytes);
  }
  ParseParameters(param_start, param_end);

  // Frame rate: POINT:RATE, else the header.
  const std::optional<double> param_rate = Scalar("POINT", "RATE");
  auto valid_rate = [](std::optional<double> r) { return r && std::isfinite(*r) && *r > 0; };
  double rate_hz;
  if (valid_rate(param_rate)) {
    rate_hz = *param_rate;
    if (valid_rate(header_rate) && std::abs(header_rate - rate_hz) > 1e-6 * rate_hz) {
      Warn("header frame rate " + std::to_string(header_rate) + " Hz disagrees with POINT:RATE " +
           std::to_string(rate_hz) + " Hz; using POINT:RATE");
    }
  } else if (valid_rate(header_rate)) {
    rate_hz = header_rate;
  } else {
    return Error(20, "no frame rate: header word 11 and POINT:RATE are missing or not positive");
  }

  // Scale: its sign says float (negative) or integer storage; its magnitude
  // scales integer samples and the residuals.
  const std::optional<double> param_scale = Scalar("POINT", "SCALE");
  double scale = header_scale;
  if (param_scale && std::isfinite(*param_scale) && *param_scale != 0.0) {
    scale = *param_scale;
  }
  if (!std::isfinite(scale) || scale == 0.0) {
    return Error(12, "POINT:SCALE (and header word 7) is 0 or not a number");
  }
  const bool header_float = header_scale < 0.0;
  const bool param_float = scale < 0.0;

  // Where the samples start.
  const std::optional<std::int64_t> param_data_block = CountParam("POINT", "DATA_START");
  auto valid_block = [&](std::int64_t b) {
    return b > static_cast<std::int64_t>(param_block) &&
           static_cast<std::size_t>(b - 1) * kBlockBytes <= size_;
  };
  std::int64_t data_block;
  if (valid_block(header_data_block)) {
    data_block = header_data_block;
    if (param_data_block && *param_data_block != data_block) {
      Warn("header data block " + std::to_string(data_block) + " disagrees with POINT:DATA_START " +
           std::to_string(*param_data_block) + "; using the header");
    }
  } else if (param_data_block && valid_block(*param_data_block)) {
    data_block = *param_data_block;
    Warn("header word 9 (data block " + std::to_string(header_data_block) +
         ") is unusable; using POINT:DATA_START " + std::to_string(data_block));
  } else {
    return Error(16, "no usable data start block (header word 9 is " +
                         std::to_string(header_data_block) + ")");
  }
  const std::size_t data_offset = static_cast<std::size_t>(data_block - 1) * kBlockBytes;
  const std::size_t data_bytes = size_ - data_offset;

  // Frame count: POINT:FRAMES, or TRIAL:ACTUAL_*_FIELD past what 16 bits (or
  // a float) hold, or the header's range. None usable: read to the end.
  const Parameter* frames_param = Find("POINT", "FRAMES");
  std::optional<std::int64_t> param_frames = frames_param ? Count(*frames_param, 0) : std::nullopt;
  std::optional<std::int64_t> trial_frames;
  {
    const auto start = TrialField("ACTUAL_START_FIELD");
    const auto end = TrialField("ACTUAL_END_FIELD");
    if (start && end && *end >= *start) trial_frames = *end - *start + 1;
  }
  const bool header_saturated = header_last == kHeaderFrameLimit;
  const std::int64_t header_frames = header_last >= header_first ? header_last - header_first + 1 : 0;
  std::optional<std::int64_t> declared = param_frames;
  std::string declared_by = "POINT:FRAMES";
  if (trial_frames &&
      (!declared || (frames_param->type == 2 && *declared == kHeaderFrameLimit) ||
       (frames_param->type == 4 && *declared >= kFloatExactLimit))) {
    declared = trial_frames;
    declared_by = "TRIAL:ACTUAL_START_FIELD..ACTUAL_END_FIELD";
  }
  bool read_to_end = false;
  if (!declared) {
    if (header_saturated) {
      read_to_end = true;
    } else {
      declared = header_frames;
    }
  } else if (*declared != header_frames && !(header_saturated && *declared > header_frames)) {
    Warn("header frames " + std::to_string(header_first) + ".." + std::to_string(header_last) + " (" +
         std::to_string(header_frames) + ") disagree with " + declared_by + " " + std::to_string(*declared) +
         "; using " + std::to_string(*declared));
  }

  // Layout of one frame: 4 words per point, then the analog words. Header
  // and parameters normally agree; when they do not, take the reading under
  // which the declared frames fill the data section.
  std::optional<std::int64_t> param_points = CountParam("POINT", "USED");
  std::optional<std::int64_t> param_analog_words;
  std::optional<std::int64_t> analog_channels = CountParam("ANALOG", "USED");
  if (analog_channels) {
    if (*analog_channels == 0) {
      param_analog_words = 0;
    } else {
      const std::optional<double> analog_rate = Scalar("ANALOG", "RATE");
      std::int64_t per_frame = 0;
      if (analog_rate && std::isfinite(*analog_rate) && *analog_rate > 0) {
        const double ratio = *analog_rate / rate_hz;
        if (ratio >= 0.5 && ratio < 1e6) per_frame = static_cast<std::int64_t>(std::llround(ratio));
        if (std::abs(ratio - static_cast<double>(per_frame)) > 1e-3 * ratio) {
          Warn("ANALOG:RATE " + std::to_string(*analog_rate) + " Hz is not a whole multiple of " +
               std::to_string(rate_hz) + " Hz");
        }
      } else {
        per_frame = header_analog_per_frame;
      }
      if (per_frame > 0) param_analog_words = *analog_channels * per_frame;
    }
  }
  struct Layout {
    std::int64_t points;
    std::int64_t analog_words;
    bool is_float;
  };
  std::vector<Layout> layouts;  // preferred first
  for (std::int64_t p : {param_points.value_or(header_points), header_points}) {
    for (std::int64_t a : {param_analog_words.value_or(header_analog_words), header_analog_words}) {
      for (bool f : {param_float, header_float}) layouts.push_back({p, a, f});
    }
  }
  auto frame_bytes_of = [](const Layout& l) {
    return static_cast<std::uint64_t>(4 * l.points + l.analog_words) * (l.is_float ? 4u : 2u);
  };
  auto fit = [&](const Layout& l) {
    const std::uint64_t fb = frame_bytes_of(l);
    if (fb == 0) return 3;  // nothing to read: only if every reading says so
    if (!declared) return data_bytes % fb < kBlockBytes ? 0 : 1;
    if (static_cast<std::uint64_t>(*declared) > data_bytes / fb) return 2;
    return data_bytes - static_cast<std::uint64_t>(*declared) * fb < kBlockBytes ? 0 : 1;
  };
  Layout layout = layouts.front();
  int best = fit(layout);
  for (const Layout& l : layouts) {
    const int score = fit(l);
    if (score < best) {
      best = score;
      layout = l;
    }
  }
  if (param_points && *param_points != header_points) {
    Warn("header says " + std::to_string(header_points) + " points, POINT:USED " +
         std::to_string(*param_points) + "; using " + std::to_string(layout.points));
  }
  if (param_analog_words && *param_analog_words != header_analog_words) {
    Warn("header says " + std::to_string(header_analog_words) +
         " analog samples per frame, ANALOG:USED x rate ratio " + std::to_string(*param_analog_words) +
         "; using " + std::to_string(layout.analog_words));
  }
  if (param_float != header_float) {
    Warn(std::string("header and POINT:SCALE disagree on float storage; reading ") +
         (layout.is_float ? "floats" : "integers"));
  }
  // Counts past the 16-bit words C3D gives them (a float parameter can say
  // anything): the file cannot hold them, and a file of no frames would
  // still have to name them all.
  if (layout.points > kMaxCount) {
    return ParamError(*Find("POINT", "USED"), std::to_string(layout.points) +
                                                  " points: more than C3D holds (" +
                                                  std::to_string(kMaxCount) + ")");
  }
  if (analog_channels && *analog_channels > kMaxCount) {
    return ParamError(*Find("ANALOG", "USED"), std::to_string(*analog_channels) +
                                                   " channels: more than C3D holds (" +
                                                   std::to_string(kMaxCount) + ")");
  }
  const std::size_t word_bytes = layout.is_float ? 4 : 2;
  const std::uint64_t frame_bytes = frame_bytes_of(layout);
  const int num_points = static_cast<int>(layout.points);

  // Frames actually present.
  std::int64_t frames = 0;
  if (frame_bytes == 0) {
    frames = declared.value_or(0);
  } else {
    const auto complete = static_cast<std::int64_t>(data_bytes / frame_bytes);
    if (read_to_end) {
      frames = complete;
    } else if (*declared > complete) {
      if (complete == 0) {
        return Error(data_offset, "the data section holds no complete frame (" +
                                      std::to_string(data_bytes) + " bytes; a frame is " +
                                      std::to_string(frame_bytes) + ")");
      }
      frames = complete;
    } else {
      frames = *declared;
    }
  }
  if (frame_bytes > 0 && (read_to_end || frames < declared.value_or(0))) {
    // Frames found by the file size include the zeros that pad the last
    // block: an all-zero frame within the last 512 bytes is padding.
    auto all_zero = [&](std::int64_t f) {
      const unsigned char* b = bytes_ + data_offset + static_cast<std::size_t>(f) * frame_bytes;
      return std::all_of(b, b + frame_bytes, [](unsigned char c) { return c == 0; });
    };
    while (frames > 0 &&
           data_offset + static_cast<std::size_t>(frames - 1) * frame_bytes + kBlockBytes > size_ &&
           all_zero(frames - 1)) {
      --frames;
    }
    if (frames == 0) {
      return Error(data_offset, "the data section holds no complete frame (only zero padding)");
    }
  }
  if (read_to_end) {
    Warn("header last frame is 65535 and there is no POINT:FRAMES; read " + std::to_string(frames) +
         " frames to the end of the file");
  } else if (frames < declared.value_or(0)) {
    Warn("file ends at byte " + std::to_string(size_) + " after " + std::to_string(frames) + " of " +
         std::to_string(*declared) + " frames; the complete frames are kept");
  }
  if (frames > std::numeric_limits<int>::max()) {
    return Error(8, "frame count " + std::to_string(frames) + " is too large");
  }

  // Labels: POINT:LABELS, then LABELS2, LABELS3, ... until every point has one.
  std::vector<std::string> labels;
  for (int k = 1; static_cast<int>(labels.size()) < num_points; ++k) {
    const Parameter* p = Find("POINT", k == 1 ? "LABELS" : "LABELS" + std::to_string(k));
    if (!p) break;
    for (std::string& s : Strings(*p)) {
      if (static_cast<int>(labels.size()) == num_points) break;
      labels.push_back(std::move(s));
    }
  }
  if (static_cast<int>(labels.size()) < num_points) {
    Warn("POINT:LABELS name " + std::to_string(labels.size()) + " of " + std::to_string(num_points) +
         " points; the others are called point_<n>");
  }
  labels.resize(static_cast<std::size_t>(num_points));
  {
    std::unordered_set<std::string> seen;
    std::unordered_map<std::string, int> next_suffix;  // keeps many repeats linear
    bool renamed = false;
    for (int i = 0; i < num_points; ++i) {
      std::string& name = labels[static_cast<std::size_t>(i)];
      if (name.empty()) name = "point_" + std::to_string(i + 1);
      if (!seen.insert(name).second) {
        renamed = true;
        int& suffix = next_suffix.try_emplace(name, 2).first->second;
        std::string candidate;
        do {
          candidate = name + "_" + std::to_string(suffix++);
        } while (!seen.insert(candidate).second);
        name = std::move(candidate);
      }
    }
    if (renamed) Warn("POINT:LABELS repeats names; repeats get a _<n> suffix");
  }

  // Units.
  LoadedMarkers loaded;
  loaded.format = MarkerFileFormat::kC3d;
  std::optional<std::string> units_text = String("POINT", "UNITS");
  LengthUnit unit = LengthUnit::kMillimetre;
  if (!units_text || units_text->empty()) {
    if (num_points > 0) Warn("no POINT:UNITS; millimetres assumed");
    loaded.length_unit = "mm";
  } else {
    const std::optional<LengthUnit> parsed = ParseLengthUnit(*units_text);
    if (!parsed || *parsed == LengthUnit::kCmuAsf) {
      return ParamError(*Find("POINT", "UNITS"), "unknown length unit '" + Printable(*units_text) + "'");
    }
    unit = *parsed;
    loaded.length_unit = *units_text;
  }
  const UnitScale units = ScaleFor(unit);

  // Up axis from the screen axes (Y_SCREEN is vertical on screen).
  Axis up_axis = Axis::kZ;
  if (std::optional<std::string> y_screen = String("POINT", "Y_SCREEN")) {
    std::string_view s = *y_screen;
    const bool negative = !s.empty() && s.front() == '-';
    if (!s.empty() && (s.front() == '+' || s.front() == '-')) s.remove_prefix(1);
    const std::string axis = Upper(s);
    if (axis == "X" || axis == "Y" || axis == "Z") {
      up_axis = axis == "X" ? Axis::kX : axis == "Y" ? Axis::kY : Axis::kZ;
      if (negative) Warn("POINT:Y_SCREEN is " + *y_screen + ": up axis " + axis + " (sign not kept)");
    } else {
      Warn("POINT:Y_SCREEN '" + Printable(*y_screen) + "' is not an axis; Z up assumed");
    }
  }

  MarkerTrajectories& t = loaded.trajectories;
  t.marker_names = std::move(labels);
  t.frame_rate_hz = rate_hz;
  t.num_frames = static_cast<int>(frames);
  t.first_frame_number = static_cast<int>(header_first);
  // Frame number 1 is time 0, as OpenSim and most tools count.
  t.first_time_s = static_cast<double>(header_first - 1) / rate_hz;
  t.up_axis = up_axis;
  const std::size_t samples = static_cast<std::size_t>(frames) * static_cast<std::size_t>(num_points);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  t.positions_m.assign(samples, Eigen::Vector3d::Constant(nan));
  t.residual_m.assign(samples, -1.0f);
  t.camera_mask.assign(samples, 0);
  const double residual_scale = std::abs(scale);
  for (std::size_t f = 0; f < static_cast<std::size_t>(frames) && num_points > 0; ++f) {
    const unsigned char* frame = bytes_ + data_offset + f * frame_bytes;
    for (int m = 0; m < num_points; ++m) {
      const unsigned char* b = frame + static_cast<std::size_t>(m) * 4 * word_bytes;
      double xyz[3];
      int residual_word;
      if (layout.is_float) {
        for (int k = 0; k < 3; ++k) xyz[k] = codec.F32(b + 4 * k);
        // The fourth float holds the 16-bit residual word as a number.
        const float w = codec.F32(b + 12);
        residual_word = !(w >= 0.0f) ? -1 : w >= 32767.0f ? 32767 : static_cast<int>(w);
      } else {
        for (int k = 0; k < 3; ++k) xyz[k] = codec.I16(b + 2 * k) * scale;
        residual_word = codec.I16(b + 6);
      }
      if (residual_word < 0 || !std::isfinite(xyz[0]) || !std::isfinite(xyz[1]) || !std::isfinite(xyz[2])) {
        continue;  // missing: NaN, residual -1, no cameras
      }
      const std::size_t i = f * static_cast<std::size_t>(num_points) + static_cast<std::size_t>(m);
      t.positions_m[i] = {units.ToMetres(xyz[0]), units.ToMetres(xyz[1]), units.ToMetres(xyz[2])};
      t.residual_m[i] = static_cast<float>(units.ToMetres((residual_word & 0xff) * residual_scale));
      t.camera_mask[i] = static_cast<std::uint8_t>((residual_word >> 8) & 0x7f);
    }
  }
  loaded.processor = std::string(ProcessorName(processor));
  loaded.storage = layout.is_float ? "float" : "integer";
  if (analog_channels) {
    loaded.analog_channels = static_cast<int>(*analog_channels);
  } else if (layout.analog_words > 0) {
    loaded.analog_channels = header_analog_per_frame > 0
                                 ? static_cast<int>(layout.analog_words / header_analog_per_frame)
                                 : static_cast<int>(layout.analog_words);
  }
  if (layout.analog_words > 0 &&
      !ReadAnalog(frames, data_offset, static_cast<std::size_t>(frame_bytes),
                  4 * static_cast<std::size_t>(num_points), layout.analog_words, layout.is_float,
                  &loaded.analog)) {
    loaded.analog = C3dAnalog();
  }
  loaded.c3d_parameters = KeptParameters();
  loaded.warnings = std::move(warnings_);
  return loaded;
}

// ---------------------------------------------------------------- writing

void PutU16(std::string& out, std::uint16_t v) {
  out += static_cast<char>(v & 0xff);
  out += static_cast<char>(v >> 8);
}
void PutF32(std::string& out, float f) {
  const std::uint32_t bits = BitsFromFloat(f);
  for (int k = 0; k < 4; ++k) out += static_cast<char>((bits >> (8 * k)) & 0xff);
}
void SetU16(std::string& out, std::size_t at, std::uint16_t v) {
  out[at] = static_cast<char>(v & 0xff);
  out[at + 1] = static_cast<char>(v >> 8);
}
void SetF32(std::string& out, std::size_t at, float f) {
  const std::uint32_t bits = BitsFromFloat(f);
  for (int k = 0; k < 4; ++k) out[at + static_cast<std::size_t>(k)] = static_cast<char>((bits >> (8 * k)) & 0xff);
}

// Intel parameter records, chained by their next-record offsets.
class ParameterWriter {
 public:
  void Group(int id, std::string_view name, std::string_view description) {
    std::string r;
    Start(r, name, static_cast<std::int8_t>(-id));
    r += static_cast<char>(description.size());
    r += description;
    records_.push_back({std::move(r), name.size()});
  }
  void Param(int group, std::string_view name, int type, const std::vector<int>& dims,
             const std::string& data, std::string_view description) {
    std::string r;
    Start(r, name, static_cast<std::int8_t>(group));
    r += static_cast<char>(static_cast<std::int8_t>(type));
    r += static_cast<char>(dims.size());
    for (int d : dims) r += static_cast<char>(d);
    r += data;
    r += static_cast<char>(description.size());
    r += description;
    records_.push_back({std::move(r), name.size()});
  }
  void Int16(int group, std::string_view name, std::vector<std::uint16_t> values, bool array,
             std::string_view description) {
    std::string data;
    for (std::uint16_t v : values) PutU16(data, v);
    Param(group, name, 2, array ? std::vector<int>{static_cast<int>(values.size())} : std::vector<int>{},
          data, description);
  }
  void Float(int group, std::string_view name, float value, std::string_view description) {
    std::string data;
    PutF32(data, value);
    Param(group, name, 4, {}, data, description);
  }
  void Floats(int group, std::string_view name, const std::vector<float>& values,
              std::string_view description) {
    std::string data;
    for (float v : values) PutF32(data, v);
    Param(group, name, 4, {static_cast<int>(values.size())}, data, description);
  }
  void Text(int group, std::string_view name, std::string_view text, std::string_view description) {
    Param(group, name, -1, {static_cast<int>(text.size())}, std::string(text), description);
  }
  void Texts(int group, std::string_view name, const std::vector<std::string>& texts,
             std::string_view description) {
    std::size_t width = 1;
    for (const std::string& s : texts) width = std::max(width, s.size());
    std::string data;
    for (const std::string& s : texts) data += s + std::string(width - s.size(), ' ');
    Param(group, name, -1, {static_cast<int>(width), static_cast<int>(texts.size())}, data,
          description);
  }
  // The records, each pointing at the next; the last one's offset is 0.
  std::string Finish() const {
    std::string out;
    for (std::size_t i = 0; i < records_.size(); ++i) {
      std::string r = records_[i].bytes;
      const std::size_t word = 2 + records_[i].name_length;
      SetU16(r, word, i + 1 < records_.size() ? static_cast<std::uint16_t>(r.size() - word) : 0);
      out += r;
    }
    return out;
  }

 private:
  static void Start(std::string& r, std::string_view name, std::int8_t id) {
    r += static_cast<char>(name.size());
    r += static_cast<char>(id);
    r += name;
    PutU16(r, 0);  // next-record offset, set by Finish
  }
  struct Record {
    std::string bytes;
    std::size_t name_length;
  };
  std::vector<Record> records_;
};

// Residual resolution: the smallest power of two (exact in float, so a file
// we wrote re-writes to the same residuals) that fits the largest residual
// in the 8 bits C3D gives it, and at least about 10 um.
double ResidualScale(const MarkerTrajectories& t, const UnitScale& units) {
  double largest = 0.0;
  for (float r : t.residual_m) {
    if (std::isfinite(r) && r > 0) largest = std::max(largest, units.FromMetres(r));
  }
  const double needed = std::max(largest / 255.0 * (1.0 - 1e-6), units.FromMetres(1e-5));
  // Capped well inside float range; larger residuals saturate at 255 steps.
  return std::ldexp(1.0, std::min(120, static_cast<int>(std::ceil(std::log2(needed)))));
}

// Splits `items` into parameters of at most 255 (a dimension is one byte):
// base, base2, base3, ...; one (empty) parameter when there are none.
template <typename T, typename Write>
void Chunked(const std::vector<T>& items, const std::string& base, Write write) {
  for (std::size_t start = 0, k = 1; start < items.size() || k == 1;
       start += kLabelsPerParameter, ++k) {
    const std::size_t end = std::min(items.size(), start + kLabelsPerParameter);
    write(k == 1 ? base : base + std::to_string(k),
          std::vector<T>(items.begin() + static_cast<std::ptrdiff_t>(start),
                         items.begin() + static_cast<std::ptrdiff_t>(end)));
  }
}

Status CheckAnalog(const C3dAnalog& a, std::int64_t frames) {
  const auto channels = static_cast<std::size_t>(a.num_channels());
  if (a.samples_per_frame < 1) {
    return InvalidArgumentError("C3D analog channels need at least one sample per frame, not " +
                                std::to_string(a.samples_per_frame));
  }
  if (static_cast<std::int64_t>(channels) * a.samples_per_frame > kMaxCount) {
    return InvalidArgumentError("C3D holds at most 65535 analog samples per frame, not " +
                                std::to_string(channels) + " channels x " +
                                std::to_string(a.samples_per_frame));
  }
  if (a.descriptions.size() != channels || a.units.size() != channels ||
      a.scale.size() != channels || a.offset.size() != channels) {
    return InvalidArgumentError(
        "C3D analog channels: labels, descriptions, units, scales and offsets must "
        "have one entry per channel");
  }
  if (a.raw.size() !=
      static_cast<std::size_t>(frames) * channels * static_cast<std::size_t>(a.samples_per_frame)) {
    return InvalidArgumentError("C3D analog channels: " + std::to_string(a.raw.size()) +
                                " samples for " + std::to_string(frames) + " frames of " +
                                std::to_string(channels) + " channels x " +
                                std::to_string(a.samples_per_frame));
  }
  for (const std::vector<std::string>* texts : {&a.labels, &a.descriptions, &a.units}) {
    for (const std::string& text : *texts) {
      if (text.size() > 255) {
        return InvalidArgumentError("C3D analog text longer than 255 characters: " +
                                    text.substr(0, 40));
      }
      if (TrimLabel(text) != text) {
        return InvalidArgumentError("C3D analog text '" + text +
                                    "' starts or ends with blanks, which readers strip");
      }
    }
  }
  for (int offset : a.offset) {
    if (offset < -32768 || offset > 65535) {
      return InvalidArgumentError("C3D analog offset " + std::to_string(offset) +
                                  " does not fit 16 bits");
    }
  }
  if (!std::isfinite(a.gen_scale)) {
    return InvalidArgumentError("C3D analog GEN_SCALE is not finite");
  }
  return Status::Ok();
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

Status CheckWritable(const MarkerTrajectories& t) {
  MOCAP_RETURN_IF_ERROR(ValidateTrajectories(t));
  if (t.num_markers() > 65535) {
    return InvalidArgumentError("C3D holds at most 65535 points, not " + std::to_string(t.num_markers()));
  }
  for (const std::string& name : t.marker_names) {
    if (name.size() > 255) return InvalidArgumentError("C3D label longer than 255 characters: " + name.substr(0, 40));
    if (TrimLabel(name) != name) {
      return InvalidArgumentError("C3D label '" + name + "' starts or ends with blanks, which readers strip");
    }
  }
  if (t.first_frame_number < 0 || t.first_frame_number > kHeaderFrameLimit) {
    return InvalidArgumentError("C3D first frame must be 0..65535, not " + std::to_string(t.first_frame_number));
  }
  if (!(t.frame_rate_hz <= std::numeric_limits<float>::max())) {
    return InvalidArgumentError("frame rate too large for C3D");
  }
  return Status::Ok();
}

}  // namespace

Result<LoadedMarkers> ParseC3d(std::string_view bytes, std::string_view file_name) {
  return C3dReader(bytes, file_name).Read();
}

Result<std::string> FormatC3d(const MarkerTrajectories& t, const C3dWriteOptions& options) {
  MOCAP_RETURN_IF_ERROR(CheckWritable(t));
  const C3dAnalog* analog =
      options.analog != nullptr && options.analog->num_channels() > 0 ? options.analog : nullptr;
  if (analog) MOCAP_RETURN_IF_ERROR(CheckAnalog(*analog, t.num_frames));
  // Carried parameters: their groups get ids after ours, in order of appearance.
  std::vector<const C3dParameter*> carried;
  std::vector<std::string> carried_groups;
  if (options.parameters) {
    for (const C3dParameter& p : *options.parameters) {
      if (IsDerivedParameter(p.group, p.name)) continue;
      MOCAP_RETURN_IF_ERROR(CheckParameter(p));
      carried.push_back(&p);
      if (p.group != "POINT" && p.group != "ANALOG" && p.group != "TRIAL" &&
          std::find(carried_groups.begin(), carried_groups.end(), p.group) ==
              carried_groups.end()) {
        carried_groups.push_back(p.group);
      }
    }
  }
  if (carried_groups.size() > 120)
    return InvalidArgumentError("C3D holds at most 127 parameter groups");
  const int channels = analog ? analog->num_channels() : 0;
  const int samples_per_frame = analog ? analog->samples_per_frame : 0;
  const std::size_t analog_words =
      static_cast<std::size_t>(channels) * static_cast<std::size_t>(samples_per_frame);
  if (options.unit != LengthUnit::kMillimetre && options.unit != LengthUnit::kCentimetre &&
      options.unit != LengthUnit::kMetre) {
    return InvalidArgumentError("C3D output units must be mm, cm or m, not " +
                                std::string(LengthUnitName(options.unit)));
  }
  const UnitScale units = ScaleFor(options.unit);
  const double residual_scale = ResidualScale(t, units);
  const int n = t.num_markers();
  const std::int64_t frames = t.num_frames;
  const std::int64_t first = t.first_frame_number;
  const std::int64_t last = first + frames - 1;
  const auto rate = static_cast<float>(t.frame_rate_hz);
  if (!(rate > 0.0f)) return InvalidArgumentError("frame rate too small for a 32-bit float");

  // Up axis -> screen axes: Y_SCREEN is the vertical one.
  const char* x_screen = "+X";
  const char* y_screen = "+Z";
  if (t.up_axis == Axis::kY) y_screen = "+Y";
  if (t.up_axis == Axis::kX) {
    x_screen = "+Y";
    y_screen = "+X";
  }

  auto parameters = [&](std::uint16_t data_block) {
    ParameterWriter w;
    constexpr int kPoint = 1, kAnalog = 2, kTrial = 3, kManufacturer = 4;
    w.Group(kPoint, "POINT", "3-D point parameters");
    w.Int16(kPoint, "USED", {static_cast<std::uint16_t>(n)}, false, "Number of points");
    if (frames <= kHeaderFrameLimit) {
      w.Int16(kPoint, "FRAMES", {static_cast<std::uint16_t>(frames)}, false, "Number of frames");
    } else {
      // 16 bits do not hold it: a float (exact to 2^24), and TRIAL below.
      w.Float(kPoint, "FRAMES", static_cast<float>(frames), "Number of frames");
    }
    w.Int16(kPoint, "DATA_START", {data_block}, false, "First data block");
    w.Float(kPoint, "SCALE", static_cast<float>(-residual_scale), "Negative: float data; residual unit");
    w.Float(kPoint, "RATE", rate, "Frame rate (Hz)");
    w.Text(kPoint, "UNITS", LengthUnitName(options.unit), "Length unit");
    w.Text(kPoint, "X_SCREEN", x_screen, "Screen right");
    w.Text(kPoint, "Y_SCREEN", y_screen, "Screen up: the lab's vertical axis");
    Chunked(t.marker_names, "LABELS",
            [&](const std::string& name, const std::vector<std::string>& chunk) {
              w.Texts(kPoint, name, chunk, "Point labels");
            });
    w.Group(kAnalog, "ANALOG", "Analog parameters");
    w.Int16(kAnalog, "USED", {static_cast<std::uint16_t>(channels)}, false,
            "Number of analog channels");
    w.Float(kAnalog, "RATE", static_cast<float>(t.frame_rate_hz * std::max(1, samples_per_frame)),
            "Analog rate (Hz)");
    if (analog) {
      w.Float(kAnalog, "GEN_SCALE", analog->gen_scale,
              "General scale: value = (raw - OFFSET) * SCALE * GEN_SCALE");
      Chunked(analog->labels, "LABELS",
              [&](const std::string& name, const std::vector<std::string>& chunk) {
                w.Texts(kAnalog, name, chunk, "Channel labels");
              });
      Chunked(analog->descriptions, "DESCRIPTIONS",
              [&](const std::string& name, const std::vector<std::string>& chunk) {
                w.Texts(kAnalog, name, chunk, "Channel descriptions");
              });
      Chunked(analog->units, "UNITS",
              [&](const std::string& name, const std::vector<std::string>& chunk) {
                w.Texts(kAnalog, name, chunk, "Channel units");
              });
      Chunked(analog->scale, "SCALE",
              [&](const std::string& name, const std::vector<float>& chunk) {
                w.Floats(kAnalog, name, chunk, "Channel scales");
              });
      Chunked(analog->offset, "OFFSET",
              [&](const std::string& name, const std::vector<int>& chunk) {
                std::vector<std::uint16_t> words;
                for (int v : chunk) words.push_back(static_cast<std::uint16_t>(v));
                w.Int16(kAnalog, name, words, true, "Channel offsets");
              });
    }
    w.Group(kTrial, "TRIAL", "Trial parameters");
    auto split = [](std::int64_t v) {
      const auto u = static_cast<std::uint32_t>(std::max<std::int64_t>(v, 0));
      return std::vector<std::uint16_t>{static_cast<std::uint16_t>(u & 0xffff),
                                        static_cast<std::uint16_t>(u >> 16)};
    };
    w.Int16(kTrial, "ACTUAL_START_FIELD", split(first), true, "First frame (32 bits, low word first)");
    w.Int16(kTrial, "ACTUAL_END_FIELD", split(frames > 0 ? last : first), true, "Last frame (32 bits)");
    w.Group(kManufacturer, "MANUFACTURER", "Writer");
    w.Text(kManufacturer, "SOFTWARE", "mocap", "Software that wrote the file");
    for (std::size_t g = 0; g < carried_groups.size(); ++g) {
      w.Group(kManufacturer + 1 + static_cast<int>(g), carried_groups[g], "");
    }
    for (const C3dParameter* p : carried) {
      int group = p->group == "POINT"    ? kPoint
                  : p->group == "ANALOG" ? kAnalog
                  : p->group == "TRIAL"  ? kTrial
                                         : 0;
      if (group == 0) {
        group = kManufacturer + 1 +
                static_cast<int>(std::find(carried_groups.begin(), carried_groups.end(), p->group) -
                                 carried_groups.begin());
      }
      w.Param(group, p->name, p->type, p->dims, p->data, p->description.substr(0, 255));
    }
    return w.Finish();
  };
  std::string records = parameters(0);
  const std::size_t param_blocks = (4 + records.size() + 2 + kBlockBytes - 1) / kBlockBytes;
  if (param_blocks > 255) return InvalidArgumentError("C3D parameter section too large (too many labels)");
  const auto data_block = static_cast<std::uint16_t>(2 + param_blocks);
  records = parameters(data_block);

  std::string out(kBlockBytes, '\0');
  out[0] = 2;  // parameters start in block 2
  out[1] = static_cast<char>(kParameterKey);
  SetU16(out, 2, static_cast<std::uint16_t>(n));
  SetU16(out, 4, static_cast<std::uint16_t>(analog_words));        // analog samples per frame
  SetU16(out, 18, static_cast<std::uint16_t>(samples_per_frame));  // word 10: per channel
  SetU16(out, 6, static_cast<std::uint16_t>(first));
  SetU16(out, 8, static_cast<std::uint16_t>(std::clamp<std::int64_t>(last, 0, kHeaderFrameLimit)));
  SetF32(out, 12, static_cast<float>(-residual_scale));
  SetU16(out, 16, data_block);
  SetF32(out, 20, rate);
  SetU16(out, 2 * 149, 12345);  // word 150: key for 4-character event labels

  const std::size_t param_start = out.size();
  out += static_cast<char>(1);
  out += static_cast<char>(kParameterKey);
  out += static_cast<char>(param_blocks);
  out += static_cast<char>(kIntelByte);
  out += records;
  out.resize(param_start + param_blocks * kBlockBytes, '\0');

  const std::size_t samples = static_cast<std::size_t>(frames) * static_cast<std::size_t>(n);
  out.reserve(out.size() + samples * 16 + static_cast<std::size_t>(frames) * analog_words * 4 +
              kBlockBytes);
  // Each frame: its points (x, y, z, residual word), then its analog words.
  for (std::size_t f = 0; f < static_cast<std::size_t>(frames); ++f) {
    for (std::size_t m = 0; m < static_cast<std::size_t>(n); ++m) {
      const std::size_t i = f * static_cast<std::size_t>(n) + m;
      const Eigen::Vector3d& p = t.positions_m[i];
      if (!p.allFinite()) {
        for (int k = 0; k < 3; ++k) PutF32(out, 0.0f);
        PutF32(out, -1.0f);
        continue;
      }
      for (int k = 0; k < 3; ++k) {
        const auto v = static_cast<float>(units.FromMetres(p[k]));
        if (!std::isfinite(v)) {
          return InvalidArgumentError("marker " + t.marker_names[m] + " at frame " +
                                      std::to_string(f) +
                                      ": position too large for a 32-bit float in " +
                                      std::string(LengthUnitName(options.unit)));
        }
        PutF32(out, v);
      }
      long residual_steps = 0;
      if (!t.residual_m.empty() && t.residual_m[i] > 0 && std::isfinite(t.residual_m[i])) {
        residual_steps =
            std::clamp(std::lround(units.FromMetres(t.residual_m[i]) / residual_scale), 0L, 255L);
      }
      // Bit 7 of the mask byte is the word's sign, which marks missing samples.
      const int mask = t.camera_mask.empty() ? 0 : (t.camera_mask[i] & 0x7f);
      PutF32(out, static_cast<float>(mask << 8 | residual_steps));
    }
    for (std::size_t a = 0; a < analog_words; ++a) PutF32(out, analog->raw[f * analog_words + a]);
  }
  out.resize((out.size() + kBlockBytes - 1) / kBlockBytes * kBlockBytes, '\0');
  return out;
}

}  // namespace mocap::reconstruct
