// C3D writing (https://www.c3d.org, "The C3D File Format User Guide"): the
// plainest file that every reader accepts: Intel, float storage, points,
// analog channels given to it, and parameters carried over from a file read
// before.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "c3d_format.h"
#include "mocap/reconstruct/marker_files.h"

namespace mocap::reconstruct::c3d {
namespace {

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
  for (int k = 0; k < 4; ++k)
    out[at + static_cast<std::size_t>(k)] = static_cast<char>((bits >> (8 * k)) & 0xff);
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
    Param(group, name, 2,
          array ? std::vector<int>{static_cast<int>(values.size())} : std::vector<int>{}, data,
          description);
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

Status CheckWritable(const MarkerTrajectories& t) {
  MOCAP_RETURN_IF_ERROR(ValidateTrajectories(t));
  if (t.num_markers() > 65535) {
    return InvalidArgumentError("C3D holds at most 65535 points, not " +
                                std::to_string(t.num_markers()));
  }
  for (const std::string& name : t.marker_names) {
    if (name.size() > 255)
      return InvalidArgumentError("C3D label longer than 255 characters: " + name.substr(0, 40));
    if (TrimLabel(name) != name) {
      return InvalidArgumentError("C3D label '" + name +
                                  "' starts or ends with blanks, which readers strip");
    }
  }
  if (t.first_frame_number < 0 || t.first_frame_number > kHeaderFrameLimit) {
    return InvalidArgumentError("C3D first frame must be 0..65535, not " +
                                std::to_string(t.first_frame_number));
  }
  if (!(t.frame_rate_hz <= std::numeric_limits<float>::max())) {
    return InvalidArgumentError("frame rate too large for C3D");
  }
  return Status::Ok();
}

// Parameters carried over from a file read before.
struct CarriedParameters {
  std::vector<const C3dParameter*> parameters;
  // Their groups other than ours, in order of appearance: ids after ours.
  std::vector<std::string> groups;
};

Result<CarriedParameters> CarriedFrom(const C3dWriteOptions& options) {
  CarriedParameters carried;
  if (options.parameters) {
    for (const C3dParameter& p : *options.parameters) {
      if (IsDerivedParameter(p.group, p.name)) continue;
      MOCAP_RETURN_IF_ERROR(CheckParameter(p));
      carried.parameters.push_back(&p);
      if (p.group != "POINT" && p.group != "ANALOG" && p.group != "TRIAL" &&
          std::find(carried.groups.begin(), carried.groups.end(), p.group) ==
              carried.groups.end()) {
        carried.groups.push_back(p.group);
      }
    }
  }
  if (carried.groups.size() > 120)
    return InvalidArgumentError("C3D holds at most 127 parameter groups");
  return carried;
}

// What one FormatC3d writes, checked.
struct WritePlan {
  const MarkerTrajectories* t = nullptr;
  const C3dAnalog* analog = nullptr;  // null: no analog channels
  LengthUnit unit = LengthUnit::kMillimetre;
  UnitScale units;
  double residual_scale = 1.0;  // one step of the residual byte, in `unit`
  CarriedParameters carried;
  int channels = 0;
  int samples_per_frame = 0;
  std::size_t analog_words = 0;  // analog samples per frame
  std::int64_t frames = 0;
  std::int64_t first = 0;  // first and last frame numbers
  std::int64_t last = 0;
  float rate_hz = 0.0f;
};

Result<WritePlan> PlanWrite(const MarkerTrajectories& t, const C3dWriteOptions& options) {
  MOCAP_RETURN_IF_ERROR(CheckWritable(t));
  WritePlan plan;
  plan.t = &t;
  plan.analog =
      options.analog != nullptr && options.analog->num_channels() > 0 ? options.analog : nullptr;
  if (plan.analog) MOCAP_RETURN_IF_ERROR(CheckAnalog(*plan.analog, t.num_frames));
  MOCAP_ASSIGN_OR_RETURN(plan.carried, CarriedFrom(options));
  plan.channels = plan.analog ? plan.analog->num_channels() : 0;
  plan.samples_per_frame = plan.analog ? plan.analog->samples_per_frame : 0;
  plan.analog_words =
      static_cast<std::size_t>(plan.channels) * static_cast<std::size_t>(plan.samples_per_frame);
  if (options.unit != LengthUnit::kMillimetre && options.unit != LengthUnit::kCentimetre &&
      options.unit != LengthUnit::kMetre) {
    return InvalidArgumentError("C3D output units must be mm, cm or m, not " +
                                std::string(LengthUnitName(options.unit)));
  }
  plan.unit = options.unit;
  plan.units = ScaleFor(options.unit);
  plan.residual_scale = ResidualScale(t, plan.units);
  plan.frames = t.num_frames;
  plan.first = t.first_frame_number;
  plan.last = plan.first + plan.frames - 1;
  plan.rate_hz = static_cast<float>(t.frame_rate_hz);
  if (!(plan.rate_hz > 0.0f))
    return InvalidArgumentError("frame rate too small for a 32-bit float");
  return plan;
}

// Group ids of the parameters we write; carried groups follow.
constexpr int kPointGroup = 1;
constexpr int kAnalogGroup = 2;
constexpr int kTrialGroup = 3;
constexpr int kManufacturerGroup = 4;

void WritePointParameters(const WritePlan& plan, std::uint16_t data_block, ParameterWriter* w) {
  const MarkerTrajectories& t = *plan.t;
  // Up axis -> screen axes: Y_SCREEN is the vertical one.
  const char* x_screen = "+X";
  const char* y_screen = "+Z";
  if (t.up_axis == Axis::kY) y_screen = "+Y";
  if (t.up_axis == Axis::kX) {
    x_screen = "+Y";
    y_screen = "+X";
  }
  w->Group(kPointGroup, "POINT", "3-D point parameters");
  w->Int16(kPointGroup, "USED", {static_cast<std::uint16_t>(t.num_markers())}, false,
           "Number of points");
  if (plan.frames <= kHeaderFrameLimit) {
    w->Int16(kPointGroup, "FRAMES", {static_cast<std::uint16_t>(plan.frames)}, false,
             "Number of frames");
  } else {
    // 16 bits do not hold it: a float (exact to 2^24), and TRIAL below.
    w->Float(kPointGroup, "FRAMES", static_cast<float>(plan.frames), "Number of frames");
  }
  w->Int16(kPointGroup, "DATA_START", {data_block}, false, "First data block");
  w->Float(kPointGroup, "SCALE", static_cast<float>(-plan.residual_scale),
           "Negative: float data; residual unit");
  w->Float(kPointGroup, "RATE", plan.rate_hz, "Frame rate (Hz)");
  w->Text(kPointGroup, "UNITS", LengthUnitName(plan.unit), "Length unit");
  w->Text(kPointGroup, "X_SCREEN", x_screen, "Screen right");
  w->Text(kPointGroup, "Y_SCREEN", y_screen, "Screen up: the lab's vertical axis");
  Chunked(t.marker_names, "LABELS",
          [&](const std::string& name, const std::vector<std::string>& chunk) {
            w->Texts(kPointGroup, name, chunk, "Point labels");
          });
}

void WriteAnalogParameters(const WritePlan& plan, ParameterWriter* w) {
  w->Group(kAnalogGroup, "ANALOG", "Analog parameters");
  w->Int16(kAnalogGroup, "USED", {static_cast<std::uint16_t>(plan.channels)}, false,
           "Number of analog channels");
  w->Float(kAnalogGroup, "RATE",
           static_cast<float>(plan.t->frame_rate_hz * std::max(1, plan.samples_per_frame)),
           "Analog rate (Hz)");
  const C3dAnalog* analog = plan.analog;
  if (!analog) return;
  w->Float(kAnalogGroup, "GEN_SCALE", analog->gen_scale,
           "General scale: value = (raw - OFFSET) * SCALE * GEN_SCALE");
  Chunked(analog->labels, "LABELS",
          [&](const std::string& name, const std::vector<std::string>& chunk) {
            w->Texts(kAnalogGroup, name, chunk, "Channel labels");
          });
  Chunked(analog->descriptions, "DESCRIPTIONS",
          [&](const std::string& name, const std::vector<std::string>& chunk) {
            w->Texts(kAnalogGroup, name, chunk, "Channel descriptions");
          });
  Chunked(analog->units, "UNITS",
          [&](const std::string& name, const std::vector<std::string>& chunk) {
            w->Texts(kAnalogGroup, name, chunk, "Channel units");
          });
  Chunked(analog->scale, "SCALE", [&](const std::string& name, const std::vector<float>& chunk) {
    w->Floats(kAnalogGroup, name, chunk, "Channel scales");
  });
  Chunked(analog->offset, "OFFSET", [&](const std::string& name, const std::vector<int>& chunk) {
    std::vector<std::uint16_t> words;
    for (int v : chunk) words.push_back(static_cast<std::uint16_t>(v));
    w->Int16(kAnalogGroup, name, words, true, "Channel offsets");
  });
}

// TRIAL, MANUFACTURER, then the carried groups and parameters.
void WriteTrialAndCarriedParameters(const WritePlan& plan, ParameterWriter* w) {
  w->Group(kTrialGroup, "TRIAL", "Trial parameters");
  auto split = [](std::int64_t v) {
    const auto u = static_cast<std::uint32_t>(std::max<std::int64_t>(v, 0));
    return std::vector<std::uint16_t>{static_cast<std::uint16_t>(u & 0xffff),
                                      static_cast<std::uint16_t>(u >> 16)};
  };
  w->Int16(kTrialGroup, "ACTUAL_START_FIELD", split(plan.first), true,
           "First frame (32 bits, low word first)");
  w->Int16(kTrialGroup, "ACTUAL_END_FIELD", split(plan.frames > 0 ? plan.last : plan.first), true,
           "Last frame (32 bits)");
  w->Group(kManufacturerGroup, "MANUFACTURER", "Writer");
  w->Text(kManufacturerGroup, "SOFTWARE", "mocap", "Software that wrote the file");
  const std::vector<std::string>& groups = plan.carried.groups;
  for (std::size_t g = 0; g < groups.size(); ++g) {
    w->Group(kManufacturerGroup + 1 + static_cast<int>(g), groups[g], "");
  }
  for (const C3dParameter* p : plan.carried.parameters) {
    int group = p->group == "POINT"    ? kPointGroup
                : p->group == "ANALOG" ? kAnalogGroup
                : p->group == "TRIAL"  ? kTrialGroup
                                       : 0;
    if (group == 0) {
      group = kManufacturerGroup + 1 +
              static_cast<int>(std::find(groups.begin(), groups.end(), p->group) - groups.begin());
    }
    w->Param(group, p->name, p->type, p->dims, p->data, p->description.substr(0, 255));
  }
}

std::string ParameterRecords(const WritePlan& plan, std::uint16_t data_block) {
  ParameterWriter w;
  WritePointParameters(plan, data_block, &w);
  WriteAnalogParameters(plan, &w);
  WriteTrialAndCarriedParameters(plan, &w);
  return w.Finish();
}

// The header block, then the parameter section of `param_blocks` blocks.
std::string HeaderAndParameters(const WritePlan& plan, const std::string& records,
                                std::size_t param_blocks, std::uint16_t data_block) {
  std::string out(kBlockBytes, '\0');
  out[0] = 2;  // parameters start in block 2
  out[1] = static_cast<char>(kParameterKey);
  SetU16(out, 2, static_cast<std::uint16_t>(plan.t->num_markers()));
  SetU16(out, 4, static_cast<std::uint16_t>(plan.analog_words));        // analog samples per frame
  SetU16(out, 18, static_cast<std::uint16_t>(plan.samples_per_frame));  // word 10: per channel
  SetU16(out, 6, static_cast<std::uint16_t>(plan.first));
  SetU16(out, 8,
         static_cast<std::uint16_t>(std::clamp<std::int64_t>(plan.last, 0, kHeaderFrameLimit)));
  SetF32(out, 12, static_cast<float>(-plan.residual_scale));
  SetU16(out, 16, data_block);
  SetF32(out, 20, plan.rate_hz);
  SetU16(out, 2 * 149, 12345);  // word 150: key for 4-character event labels

  const std::size_t param_start = out.size();
  out += static_cast<char>(1);
  out += static_cast<char>(kParameterKey);
  out += static_cast<char>(param_blocks);
  out += static_cast<char>(kIntelByte);
  out += records;
  out.resize(param_start + param_blocks * kBlockBytes, '\0');
  return out;
}

// Each frame: its points (x, y, z, residual word), then its analog words.
Status AppendFrames(const WritePlan& plan, std::string* out) {
  const MarkerTrajectories& t = *plan.t;
  const UnitScale& units = plan.units;
  const std::size_t frames = static_cast<std::size_t>(plan.frames);
  const std::size_t n = static_cast<std::size_t>(t.num_markers());
  const std::size_t analog_words = plan.analog_words;
  out->reserve(out->size() + frames * n * 16 + frames * analog_words * 4 + kBlockBytes);
  for (std::size_t f = 0; f < frames; ++f) {
    for (std::size_t m = 0; m < n; ++m) {
      const std::size_t i = f * n + m;
      const Eigen::Vector3d& p = t.positions_m[i];
      if (!p.allFinite()) {
        for (int k = 0; k < 3; ++k) PutF32(*out, 0.0f);
        PutF32(*out, -1.0f);
        continue;
      }
      for (int k = 0; k < 3; ++k) {
        const auto v = static_cast<float>(units.FromMetres(p[k]));
        if (!std::isfinite(v)) {
          return InvalidArgumentError("marker " + t.marker_names[m] + " at frame " +
                                      std::to_string(f) +
                                      ": position too large for a 32-bit float in " +
                                      std::string(LengthUnitName(plan.unit)));
        }
        PutF32(*out, v);
      }
      long residual_steps = 0;
      if (!t.residual_m.empty() && t.residual_m[i] > 0 && std::isfinite(t.residual_m[i])) {
        residual_steps = std::clamp(
            std::lround(units.FromMetres(t.residual_m[i]) / plan.residual_scale), 0L, 255L);
      }
      // Bit 7 of the mask byte is the word's sign, which marks missing samples.
      const int mask = t.camera_mask.empty() ? 0 : (t.camera_mask[i] & 0x7f);
      PutF32(*out, static_cast<float>(mask << 8 | residual_steps));
    }
    for (std::size_t a = 0; a < analog_words; ++a) {
      PutF32(*out, plan.analog->raw[f * analog_words + a]);
    }
  }
  return Status::Ok();
}

}  // namespace
}  // namespace mocap::reconstruct::c3d

namespace mocap::reconstruct {

Result<std::string> FormatC3d(const MarkerTrajectories& t, const C3dWriteOptions& options) {
  using namespace c3d;  // NOLINT(google-build-using-namespace): this file's own helpers
  MOCAP_ASSIGN_OR_RETURN(const WritePlan plan, PlanWrite(t, options));
  // The records hold the data block, which follows them: size them first.
  std::string records = ParameterRecords(plan, 0);
  const std::size_t param_blocks = (4 + records.size() + 2 + kBlockBytes - 1) / kBlockBytes;
  if (param_blocks > 255)
    return InvalidArgumentError("C3D parameter section too large (too many labels)");
  const auto data_block = static_cast<std::uint16_t>(2 + param_blocks);
  records = ParameterRecords(plan, data_block);
  std::string out = HeaderAndParameters(plan, records, param_blocks, data_block);
  MOCAP_RETURN_IF_ERROR(AppendFrames(plan, &out));
  out.resize((out.size() + kBlockBytes - 1) / kBlockBytes * kBlockBytes, '\0');
  return out;
}

}  // namespace mocap::reconstruct
