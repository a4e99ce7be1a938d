// C3D reading (https://www.c3d.org, "The C3D File Format User Guide"). The
// reader takes what real files contain: three processor formats, float or
// scaled-integer samples, analog data interleaved with the points, frame
// counts that disagree between header and parameters, files cut short.
#include <algorithm>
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

#include "c3d_format.h"
#include "mocap/reconstruct/marker_files.h"

namespace mocap::reconstruct::c3d {
namespace {

// A VAX F-float: word 0 (stored little-endian) holds sign, 8-bit exponent
// (bias 128) and the top 7 fraction bits; word 1 the low 16 fraction bits.
// The value is 0.1fff... (binary) * 2^(e-128) = (1 + f/2^23) * 2^(e-129);
// exponent 0 is zero (or, with the sign set, a "reserved operand").
float DecToFloat(const unsigned char* b) {
  const std::uint32_t word0 = static_cast<std::uint32_t>(b[0]) | static_cast<std::uint32_t>(b[1])
                                                                     << 8;
  const std::uint32_t word1 = static_cast<std::uint32_t>(b[2]) | static_cast<std::uint32_t>(b[3])
                                                                     << 8;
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
        return FloatFromBits(
            static_cast<std::uint32_t>(b[0]) | static_cast<std::uint32_t>(b[1]) << 8 |
            static_cast<std::uint32_t>(b[2]) << 16 | static_cast<std::uint32_t>(b[3]) << 24);
      case Processor::kMips:
        return FloatFromBits(
            static_cast<std::uint32_t>(b[3]) | static_cast<std::uint32_t>(b[2]) << 8 |
            static_cast<std::uint32_t>(b[1]) << 16 | static_cast<std::uint32_t>(b[0]) << 24);
      case Processor::kDec:
        return DecToFloat(b);
    }
    return 0.0f;
  }

 private:
  Processor processor_;
};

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

// What the 512-byte header says (16-bit words counted from 1).
struct Header {
  std::size_t param_block = 0;  // block of the parameter section, from 1
  std::size_t param_start = 0;  // its byte offset
  Processor processor = Processor::kIntel;
  std::int64_t points = 0;            // word 2
  std::int64_t analog_words = 0;      // word 3: analog samples per frame
  std::int64_t first = 0;             // word 4: first frame number
  std::int64_t last = 0;              // word 5: last frame number
  double scale = 0.0;                 // words 7-8: POINT:SCALE
  std::int64_t data_block = 0;        // word 9
  std::int64_t analog_per_frame = 0;  // word 10: samples per channel and frame
  double rate_hz = 0.0;               // words 11-12
};

// How many frames the file says it has.
struct DeclaredFrames {
  std::optional<std::int64_t> count;  // none: read to the end
  bool read_to_end = false;
};

// One frame: 4 words per point, then the analog words.
struct Layout {
  std::int64_t points = 0;
  std::int64_t analog_words = 0;
  bool is_float = false;
};

std::uint64_t FrameBytes(const Layout& l) {
  return static_cast<std::uint64_t>(4 * l.points + l.analog_words) * (l.is_float ? 4u : 2u);
}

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

  // The steps of Read, in order.
  Result<Header> ReadHeader();
  void ParseParameters(std::size_t start, std::size_t end);
  Result<double> FrameRate(const Header& header);
  Result<double> PointScale(const Header& header) const;
  Result<std::size_t> DataOffset(const Header& header);
  DeclaredFrames FramesDeclared(const Header& header);
  // ANALOG:USED x (ANALOG:RATE / frame rate), when the parameters say.
  std::optional<std::int64_t> AnalogWordsFromParameters(const Header& header, double rate_hz);
  Result<Layout> ChooseLayout(const Header& header, bool param_float,
                              const DeclaredFrames& declared, std::size_t data_bytes,
                              std::optional<std::int64_t> param_analog_words);
  Result<std::int64_t> FramesPresent(std::uint64_t frame_bytes, const DeclaredFrames& declared,
                                     std::size_t data_offset);
  std::vector<std::string> PointLabels(int num_points);
  Result<LengthUnit> PointUnit(int num_points, LoadedMarkers* loaded);
  Axis UpAxis();
  void ReadPoints(std::int64_t frames, std::size_t data_offset, const Layout& layout, double scale,
                  const UnitScale& units, MarkerTrajectories* t) const;

  // The parameter record at `pos` (its next-record word at `word`);
  // nullopt (with a warning) when it is damaged.
  std::optional<Parameter> ParseRecord(std::size_t pos, std::size_t word, std::size_t record_end,
                                       const std::string& name);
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
      Warn("byte " + std::to_string(pos) +
           ": parameter section ends inside a record; rest ignored");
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
    } else if (std::optional<Parameter> p = ParseRecord(pos, word, record_end, name)) {
      pending.push_back({id, std::move(*p)});
    }
    if (next == 0) break;
    pos = word + next;
  }
  // Groups may follow their parameters: names are given once all are read.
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

std::optional<Parameter> C3dReader::ParseRecord(std::size_t pos, std::size_t word,
                                                std::size_t record_end, const std::string& name) {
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
    return std::nullopt;
  }
  if (!known_type) {
    Warn("byte " + std::to_string(pos) + ": parameter " + Printable(name) + " has type " +
         std::to_string(p.type) + " (not -1, 1, 2 or 4); ignored");
    return std::nullopt;
  }
  if (p.count > (record_end - p.data_offset) / static_cast<std::size_t>(std::abs(p.type))) {
    Warn("byte " + std::to_string(pos) + ": parameter " + Printable(name) +
         "'s data runs past its record; ignored");
    return std::nullopt;
  }
  // The description follows the data: a length byte, then the text.
  const std::size_t d = p.data_offset + p.count * static_cast<std::size_t>(std::abs(p.type));
  if (d < record_end) {
    const std::size_t length = std::min<std::size_t>(bytes_[d], record_end - d - 1);
    p.description = std::string(reinterpret_cast<const char*>(bytes_ + d + 1), length);
  }
  return p;
}

const Parameter* C3dReader::Find(std::string_view group, std::string_view name) const {
  auto it = params_.find(std::string(group) + ":" + std::string(name));
  return it == params_.end() ? nullptr : &it->second;
}

std::optional<double> C3dReader::Number(const Parameter& p, std::size_t index) const {
  if (index >= p.count) return std::nullopt;
  const unsigned char* b = bytes_ + p.data_offset;
  switch (p.type) {
    case 1:
      return static_cast<double>(b[index]);
    case 2:
      return static_cast<double>(codec_->I16(b + 2 * index));
    case 4:
      return static_cast<double>(codec_->F32(b + 4 * index));
    default:
      return std::nullopt;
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

std::optional<std::int64_t> C3dReader::CountParam(std::string_view group,
                                                  std::string_view name) const {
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
  return static_cast<std::int64_t>(codec_->U16(b)) | static_cast<std::int64_t>(codec_->U16(b + 2))
                                                         << 16;
}

Result<Header> C3dReader::ReadHeader() {
  if (size_ < kBlockBytes) {
    return Error(0, "file too short for a C3D header (" + std::to_string(size_) +
                        " bytes, a header is 512)");
  }
  if (bytes_[1] != kParameterKey) {
    char hex[8];
    std::snprintf(hex, sizeof(hex), "0x%02x", bytes_[1]);
    return Error(1, std::string("not a C3D file: key byte is ") + hex + ", not 0x50");
  }
  Header header;
  header.param_block = bytes_[0];
  if (header.param_block == 0) return Error(0, "parameter block number is 0 (blocks count from 1)");
  header.param_start = (header.param_block - 1) * kBlockBytes;
  if (header.param_start + 4 > size_) {
    return Error(0, "parameter section (block " + std::to_string(header.param_block) +
                        ") lies beyond the end of the file (" + std::to_string(size_) + " bytes)");
  }
  const int processor_byte = bytes_[header.param_start + 3];
  switch (processor_byte) {
    case kIntelByte:
      header.processor = Processor::kIntel;
      break;
    case kDecByte:
      header.processor = Processor::kDec;
      break;
    case kMipsByte:
      header.processor = Processor::kMips;
      break;
    default:
      return Error(header.param_start + 3, "unknown processor type " +
                                               std::to_string(processor_byte) +
                                               " (84 Intel, 85 DEC, 86 MIPS)");
  }
  codec_.emplace(header.processor);
  const Codec& codec = *codec_;
  auto word = [&](int n) { return codec.U16(bytes_ + 2 * (n - 1)); };  // 1-based header words
  header.points = word(2);
  header.analog_words = word(3);
  header.first = word(4);
  header.last = word(5);
  header.scale = codec.F32(bytes_ + 12);
  header.data_block = word(9);
  header.analog_per_frame = word(10);
  header.rate_hz = codec.F32(bytes_ + 20);
  return header;
}

// POINT:RATE, else the header.
Result<double> C3dReader::FrameRate(const Header& header) {
  const std::optional<double> param_rate = Scalar("POINT", "RATE");
  auto valid_rate = [](std::optional<double> r) { return r && std::isfinite(*r) && *r > 0; };
  const double header_rate = header.rate_hz;
  if (valid_rate(param_rate)) {
    const double rate_hz = *param_rate;
    if (valid_rate(header_rate) && std::abs(header_rate - rate_hz) > 1e-6 * rate_hz) {
      Warn("header frame rate " + std::to_string(header_rate) + " Hz disagrees with POINT:RATE " +
           std::to_string(rate_hz) + " Hz; using POINT:RATE");
    }
    return rate_hz;
  }
  if (valid_rate(header_rate)) return header_rate;
  return Error(20, "no frame rate: header word 11 and POINT:RATE are missing or not positive");
}

// Its sign says float (negative) or integer storage; its magnitude scales
// integer samples and the residuals.
Result<double> C3dReader::PointScale(const Header& header) const {
  const std::optional<double> param_scale = Scalar("POINT", "SCALE");
  double scale = header.scale;
  if (param_scale && std::isfinite(*param_scale) && *param_scale != 0.0) {
    scale = *param_scale;
  }
  if (!std::isfinite(scale) || scale == 0.0) {
    return Error(12, "POINT:SCALE (and header word 7) is 0 or not a number");
  }
  return scale;
}

// Where the samples start: the header's block, else POINT:DATA_START.
Result<std::size_t> C3dReader::DataOffset(const Header& header) {
  const std::optional<std::int64_t> param_data_block = CountParam("POINT", "DATA_START");
  auto valid_block = [&](std::int64_t b) {
    return b > static_cast<std::int64_t>(header.param_block) &&
           static_cast<std::size_t>(b - 1) * kBlockBytes <= size_;
  };
  std::int64_t data_block;
  if (valid_block(header.data_block)) {
    data_block = header.data_block;
    if (param_data_block && *param_data_block != data_block) {
      Warn("header data block " + std::to_string(data_block) + " disagrees with POINT:DATA_START " +
           std::to_string(*param_data_block) + "; using the header");
    }
  } else if (param_data_block && valid_block(*param_data_block)) {
    data_block = *param_data_block;
    Warn("header word 9 (data block " + std::to_string(header.data_block) +
         ") is unusable; using POINT:DATA_START " + std::to_string(data_block));
  } else {
    return Error(16, "no usable data start block (header word 9 is " +
                         std::to_string(header.data_block) + ")");
  }
  return static_cast<std::size_t>(data_block - 1) * kBlockBytes;
}

// POINT:FRAMES, or TRIAL:ACTUAL_*_FIELD past what 16 bits (or a float)
// hold, or the header's range. None usable: read to the end.
DeclaredFrames C3dReader::FramesDeclared(const Header& header) {
  const Parameter* frames_param = Find("POINT", "FRAMES");
  std::optional<std::int64_t> param_frames = frames_param ? Count(*frames_param, 0) : std::nullopt;
  std::optional<std::int64_t> trial_frames;
  {
    const auto start = TrialField("ACTUAL_START_FIELD");
    const auto end = TrialField("ACTUAL_END_FIELD");
    if (start && end && *end >= *start) trial_frames = *end - *start + 1;
  }
  const bool header_saturated = header.last == kHeaderFrameLimit;
  const std::int64_t header_frames =
      header.last >= header.first ? header.last - header.first + 1 : 0;
  DeclaredFrames declared{param_frames, false};
  std::string declared_by = "POINT:FRAMES";
  if (trial_frames &&
      (!declared.count || (frames_param->type == 2 && *declared.count == kHeaderFrameLimit) ||
       (frames_param->type == 4 && *declared.count >= kFloatExactLimit))) {
    declared.count = trial_frames;
    declared_by = "TRIAL:ACTUAL_START_FIELD..ACTUAL_END_FIELD";
  }
  if (!declared.count) {
    if (header_saturated) {
      declared.read_to_end = true;
    } else {
      declared.count = header_frames;
    }
  } else if (*declared.count != header_frames &&
             !(header_saturated && *declared.count > header_frames)) {
    Warn("header frames " + std::to_string(header.first) + ".." + std::to_string(header.last) +
         " (" + std::to_string(header_frames) + ") disagree with " + declared_by + " " +
         std::to_string(*declared.count) + "; using " + std::to_string(*declared.count));
  }
  return declared;
}

std::optional<std::int64_t> C3dReader::AnalogWordsFromParameters(const Header& header,
                                                                 double rate_hz) {
  const std::optional<std::int64_t> analog_channels = CountParam("ANALOG", "USED");
  if (!analog_channels) return std::nullopt;
  if (*analog_channels == 0) return 0;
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
    per_frame = header.analog_per_frame;
  }
  if (per_frame > 0) return *analog_channels * per_frame;
  return std::nullopt;
}

// Header and parameters normally agree; when they do not, take the reading
// under which the declared frames fill the data section.
Result<Layout> C3dReader::ChooseLayout(const Header& header, bool param_float,
                                       const DeclaredFrames& declared, std::size_t data_bytes,
                                       std::optional<std::int64_t> param_analog_words) {
  const std::optional<std::int64_t> param_points = CountParam("POINT", "USED");
  const std::optional<std::int64_t> analog_channels = CountParam("ANALOG", "USED");
  const bool header_float = header.scale < 0.0;
  std::vector<Layout> layouts;  // preferred first
  for (std::int64_t p : {param_points.value_or(header.points), header.points}) {
    for (std::int64_t a : {param_analog_words.value_or(header.analog_words), header.analog_words}) {
      for (bool f : {param_float, header_float}) layouts.push_back({p, a, f});
    }
  }
  auto fit = [&](const Layout& l) {
    const std::uint64_t fb = FrameBytes(l);
    if (fb == 0) return 3;  // nothing to read: only if every reading says so
    if (!declared.count) return data_bytes % fb < kBlockBytes ? 0 : 1;
    if (static_cast<std::uint64_t>(*declared.count) > data_bytes / fb) return 2;
    return data_bytes - static_cast<std::uint64_t>(*declared.count) * fb < kBlockBytes ? 0 : 1;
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
  if (param_points && *param_points != header.points) {
    Warn("header says " + std::to_string(header.points) + " points, POINT:USED " +
         std::to_string(*param_points) + "; using " + std::to_string(layout.points));
  }
  if (param_analog_words && *param_analog_words != header.analog_words) {
    Warn("header says " + std::to_string(header.analog_words) +
         " analog samples per frame, ANALOG:USED x rate ratio " +
         std::to_string(*param_analog_words) + "; using " + std::to_string(layout.analog_words));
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
  return layout;
}

// The complete frames, less the zero padding of the last block when the
// count comes from the file size.
Result<std::int64_t> C3dReader::FramesPresent(std::uint64_t frame_bytes,
                                              const DeclaredFrames& declared,
                                              std::size_t data_offset) {
  const std::size_t data_bytes = size_ - data_offset;
  const bool read_to_end = declared.read_to_end;
  std::int64_t frames = 0;
  if (frame_bytes == 0) {
    frames = declared.count.value_or(0);
  } else {
    const auto complete = static_cast<std::int64_t>(data_bytes / frame_bytes);
    if (read_to_end) {
      frames = complete;
    } else if (*declared.count > complete) {
      if (complete == 0) {
        return Error(data_offset, "the data section holds no complete frame (" +
                                      std::to_string(data_bytes) + " bytes; a frame is " +
                                      std::to_string(frame_bytes) + ")");
      }
      frames = complete;
    } else {
      frames = *declared.count;
    }
  }
  if (frame_bytes > 0 && (read_to_end || frames < declared.count.value_or(0))) {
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
  } else if (frames < declared.count.value_or(0)) {
    Warn("file ends at byte " + std::to_string(size_) + " after " + std::to_string(frames) +
         " of " + std::to_string(*declared.count) + " frames; the complete frames are kept");
  }
  if (frames > std::numeric_limits<int>::max()) {
    return Error(8, "frame count " + std::to_string(frames) + " is too large");
  }
  return frames;
}

// POINT:LABELS, then LABELS2, LABELS3, ... until every point has one; the
// missing ones named point_<n>, repeats given a _<n> suffix.
std::vector<std::string> C3dReader::PointLabels(int num_points) {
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
    Warn("POINT:LABELS name " + std::to_string(labels.size()) + " of " +
         std::to_string(num_points) + " points; the others are called point_<n>");
  }
  labels.resize(static_cast<std::size_t>(num_points));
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
  return labels;
}

// POINT:UNITS (millimetres when absent); sets loaded->length_unit.
Result<LengthUnit> C3dReader::PointUnit(int num_points, LoadedMarkers* loaded) {
  std::optional<std::string> units_text = String("POINT", "UNITS");
  if (!units_text || units_text->empty()) {
    if (num_points > 0) Warn("no POINT:UNITS; millimetres assumed");
    loaded->length_unit = "mm";
    return LengthUnit::kMillimetre;
  }
  const std::optional<LengthUnit> parsed = ParseLengthUnit(*units_text);
  if (!parsed || *parsed == LengthUnit::kCmuAsf) {
    return ParamError(*Find("POINT", "UNITS"),
                      "unknown length unit '" + Printable(*units_text) + "'");
  }
  loaded->length_unit = *units_text;
  return *parsed;
}

// Up axis from the screen axes (Y_SCREEN is vertical on screen).
Axis C3dReader::UpAxis() {
  Axis up_axis = Axis::kZ;
  if (std::optional<std::string> y_screen = String("POINT", "Y_SCREEN")) {
    std::string_view s = *y_screen;
    const bool negative = !s.empty() && s.front() == '-';
    if (!s.empty() && (s.front() == '+' || s.front() == '-')) s.remove_prefix(1);
    const std::string axis = Upper(s);
    if (axis == "X" || axis == "Y" || axis == "Z") {
      up_axis = axis == "X" ? Axis::kX : axis == "Y" ? Axis::kY : Axis::kZ;
      if (negative)
        Warn("POINT:Y_SCREEN is " + *y_screen + ": up axis " + axis + " (sign not kept)");
    } else {
      Warn("POINT:Y_SCREEN '" + Printable(*y_screen) + "' is not an axis; Z up assumed");
    }
  }
  return up_axis;
}

// The points of every frame into `t` (sized for them): metres; missing
// samples stay NaN with residual -1 and no cameras.
void C3dReader::ReadPoints(std::int64_t frames, std::size_t data_offset, const Layout& layout,
                           double scale, const UnitScale& units, MarkerTrajectories* t) const {
  const Codec& codec = *codec_;
  const int num_points = static_cast<int>(layout.points);
  const std::size_t word_bytes = layout.is_float ? 4 : 2;
  const std::uint64_t frame_bytes = FrameBytes(layout);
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
      if (residual_word < 0 || !std::isfinite(xyz[0]) || !std::isfinite(xyz[1]) ||
          !std::isfinite(xyz[2])) {
        continue;  // missing: NaN, residual -1, no cameras
      }
      const std::size_t i = f * static_cast<std::size_t>(num_points) + static_cast<std::size_t>(m);
      t->positions_m[i] = {units.ToMetres(xyz[0]), units.ToMetres(xyz[1]), units.ToMetres(xyz[2])};
      t->residual_m[i] =
          static_cast<float>(units.ToMetres((residual_word & 0xff) * residual_scale));
      t->camera_mask[i] = static_cast<std::uint8_t>((residual_word >> 8) & 0x7f);
    }
  }
}

Result<LoadedMarkers> C3dReader::Read() {
  MOCAP_ASSIGN_OR_RETURN(const Header header, ReadHeader());
  std::size_t param_end = size_;
  if (header.data_block > static_cast<std::int64_t>(header.param_block)) {
    param_end = std::min(size_, static_cast<std::size_t>(header.data_block - 1) * kBlockBytes);
  }
  ParseParameters(header.param_start, param_end);
  MOCAP_ASSIGN_OR_RETURN(const double rate_hz, FrameRate(header));
  MOCAP_ASSIGN_OR_RETURN(const double scale, PointScale(header));
  MOCAP_ASSIGN_OR_RETURN(const std::size_t data_offset, DataOffset(header));
  const DeclaredFrames declared = FramesDeclared(header);
  const std::optional<std::int64_t> param_analog_words = AnalogWordsFromParameters(header, rate_hz);
  MOCAP_ASSIGN_OR_RETURN(
      const Layout layout,
      ChooseLayout(header, scale < 0.0, declared, size_ - data_offset, param_analog_words));
  const std::uint64_t frame_bytes = FrameBytes(layout);
  MOCAP_ASSIGN_OR_RETURN(const std::int64_t frames,
                         FramesPresent(frame_bytes, declared, data_offset));
  const int num_points = static_cast<int>(layout.points);
  std::vector<std::string> labels = PointLabels(num_points);
  LoadedMarkers loaded;
  loaded.format = MarkerFileFormat::kC3d;
  MOCAP_ASSIGN_OR_RETURN(const LengthUnit unit, PointUnit(num_points, &loaded));

  MarkerTrajectories& t = loaded.trajectories;
  t.up_axis = UpAxis();
  t.marker_names = std::move(labels);
  t.frame_rate_hz = rate_hz;
  t.num_frames = static_cast<int>(frames);
  t.first_frame_number = static_cast<int>(header.first);
  // Frame number 1 is time 0, as OpenSim and most tools count.
  t.first_time_s = static_cast<double>(header.first - 1) / rate_hz;
  const std::size_t samples =
      static_cast<std::size_t>(frames) * static_cast<std::size_t>(num_points);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  t.positions_m.assign(samples, Eigen::Vector3d::Constant(nan));
  t.residual_m.assign(samples, -1.0f);
  t.camera_mask.assign(samples, 0);
  ReadPoints(frames, data_offset, layout, scale, ScaleFor(unit), &t);

  loaded.processor = std::string(ProcessorName(header.processor));
  loaded.storage = layout.is_float ? "float" : "integer";
  if (const std::optional<std::int64_t> analog_channels = CountParam("ANALOG", "USED")) {
    loaded.analog_channels = static_cast<int>(*analog_channels);
  } else if (layout.analog_words > 0) {
    loaded.analog_channels = header.analog_per_frame > 0
                                 ? static_cast<int>(layout.analog_words / header.analog_per_frame)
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

}  // namespace
}  // namespace mocap::reconstruct::c3d

namespace mocap::reconstruct {

Result<LoadedMarkers> ParseC3d(std::string_view bytes, std::string_view file_name) {
  return c3d::C3dReader(bytes, file_name).Read();
}

}  // namespace mocap::reconstruct
