// C3D reader and writer. Reader cases are built byte by byte here, by an
// encoder written independently of the library (VAX floats, big-endian
// words, analog data, LABELS2, odd frame counts), so that reader and writer
// cannot share a misreading of the format.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "mocap/reconstruct/marker_files.h"
#include "mocap/testing/command.h"
#include "mocap/testing/marker_comparison.h"
#include "mocap/testing/shared_data.h"

namespace mocap::reconstruct {
namespace {

using ::testing::HasSubstr;


// ------------------------------------------------------------ test encoder

enum class Proc { kIntel, kDec, kMips };

std::uint32_t Bits(float f) {
  std::uint32_t b;
  std::memcpy(&b, &f, 4);
  return b;
}

// IEEE single -> VAX F (normal numbers): the VAX exponent is 2 more
// (0.1f x 2^(e-128) against 1.f x 2^(e-127)); the two 16-bit halves are
// stored high half first, each little-endian.
std::array<unsigned char, 4> VaxBytes(float f) {
  if (f == 0.0f) return {0, 0, 0, 0};
  const std::uint32_t ieee = Bits(f);
  const std::uint32_t exponent = (ieee >> 23) & 0xff;
  EXPECT_TRUE(exponent > 0 && exponent < 254) << "test value not representable: " << f;
  const std::uint32_t vax = (ieee & 0x807fffffu) | (exponent + 2) << 23;
  const std::uint32_t high = vax >> 16, low = vax & 0xffff;
  return {static_cast<unsigned char>(high & 0xff), static_cast<unsigned char>(high >> 8),
          static_cast<unsigned char>(low & 0xff), static_cast<unsigned char>(low >> 8)};
}

struct Encoder {
  Proc proc = Proc::kIntel;
  void U16(std::string& out, int v) const {
    const auto u = static_cast<std::uint16_t>(v);
    if (proc == Proc::kMips) {
      out += static_cast<char>(u >> 8);
      out += static_cast<char>(u & 0xff);
    } else {
      out += static_cast<char>(u & 0xff);
      out += static_cast<char>(u >> 8);
    }
  }
  void F32(std::string& out, float f) const {
    if (proc == Proc::kDec) {
      for (unsigned char c : VaxBytes(f)) out += static_cast<char>(c);
      return;
    }
    const std::uint32_t b = Bits(f);
    for (int k = 0; k < 4; ++k) {
      const int shift = proc == Proc::kMips ? 8 * (3 - k) : 8 * k;
      out += static_cast<char>((b >> shift) & 0xff);
    }
  }
};

// One sample as stored: coordinates in file units (integers for integer
// storage, before the scale) and the residual word (-1: missing).
struct RawSample {
  float x = 0, y = 0, z = 0;
  int residual_word = 0;
};

struct BuildSpec {
  Proc proc = Proc::kIntel;
  bool float_storage = true;
  float scale = -0.25f;  // POINT:SCALE (and header), sign set from storage
  float rate_hz = 100.0f;
  int first_frame = 1;
  int frames = 4;
  std::vector<std::string> labels = {"A", "B", "C"};
  std::string units = "mm";
  std::string y_screen;  // empty: no X_SCREEN/Y_SCREEN
  int analog_channels = 0;
  int analog_per_frame = 0;  // samples per channel per point frame
  // Header overrides (-1: consistent values).
  int header_last = -1;
  int header_analog_words = -1;
  int header_points = -1;
  // TRIAL:ACTUAL_START_FIELD/END_FIELD (32-bit) when > 0.
  long long trial_end = 0;
  // POINT:FRAMES: -1 consistent, -2 absent; written as a float if asked.
  long long point_frames = -1;
  bool point_frames_float = false;
  // POINT:USED / ANALOG:USED written instead of the true counts when >= 0;
  // as floats if asked (a float parameter can hold any count).
  long long point_used = -1;
  long long analog_used = -1;
  bool used_as_float = false;
  // ANALOG:LABELS ("CH<n>"), DESCRIPTIONS, UNITS ("V"), SCALE, OFFSET and
  // GEN_SCALE (AnalogScale, AnalogOffset, 0.5) for the channels.
  bool analog_parameters = false;
  std::function<RawSample(int frame, int point)> sample;
};

// Analog sample `word` (sample-major: sample * channels + channel) of a frame,
// and the channels' scales and offsets as BuildC3d writes them.
int AnalogValue(int frame, int word) { return 30000 + word + 3 * frame; }
float AnalogScale(int channel) { return 0.25f * static_cast<float>(channel + 1); }
int AnalogOffset(int channel) { return 10 * channel - 5; }

// A record: nchars (negative when locked), id, name, next offset, body.
void Record(const Encoder& e, std::string& out, std::string_view name, int id, const std::string& body,
            bool locked = false) {
  out += static_cast<char>(locked ? -static_cast<int>(name.size()) : static_cast<int>(name.size()));
  out += static_cast<char>(static_cast<std::int8_t>(id));
  out += name;
  e.U16(out, static_cast<int>(body.size() + 2));
  out += body;
}

std::string ParamBody(int type, std::vector<int> dims, const std::string& data) {
  std::string b;
  b += static_cast<char>(static_cast<std::int8_t>(type));
  b += static_cast<char>(dims.size());
  for (int d : dims) b += static_cast<char>(d);
  b += data;
  b += static_cast<char>(0);  // no description
  return b;
}

std::string BuildC3d(const BuildSpec& s) {
  const Encoder e{s.proc};
  const int points = static_cast<int>(s.labels.size());
  const float scale = s.float_storage ? -std::abs(s.scale) : std::abs(s.scale);
  const int analog_words = s.analog_channels * s.analog_per_frame;
  std::string params;
  auto i16 = [&](int v) {
    std::string d;
    e.U16(d, v);
    return d;
  };
  auto f32 = [&](float v) {
    std::string d;
    e.F32(d, v);
    return d;
  };
  // Parameters before their group's record, one locked: order is free.
  auto count = [&](long long v) {
    return s.used_as_float ? ParamBody(4, {}, f32(static_cast<float>(v)))
                           : ParamBody(2, {}, i16(static_cast<int>(v)));
  };
  Record(e, params, "USED", 1, count(s.point_used >= 0 ? s.point_used : points), true);
  Record(e, params, "POINT", -1, std::string(1, '\0'));
  Record(e, params, "SCALE", 1, ParamBody(4, {}, f32(scale)));
  Record(e, params, "RATE", 1, ParamBody(4, {}, f32(s.rate_hz)));
  if (s.point_frames != -2) {
    const long long frames = s.point_frames == -1 ? s.frames : s.point_frames;
    Record(e, params, "FRAMES", 1,
           s.point_frames_float ? ParamBody(4, {}, f32(static_cast<float>(frames)))
                                : ParamBody(2, {}, i16(static_cast<int>(frames))));
  }
  if (!s.units.empty()) {
    Record(e, params, "UNITS", 1, ParamBody(-1, {static_cast<int>(s.units.size())}, s.units));
  }
  if (!s.y_screen.empty()) {
    Record(e, params, "X_SCREEN", 1, ParamBody(-1, {2}, "+X"));
    Record(e, params, "Y_SCREEN", 1, ParamBody(-1, {2}, s.y_screen));
  }
  // Labels 8 wide, padded with spaces, 255 per parameter.
  for (int start = 0, k = 1; start < points; start += 255, ++k) {
    const int n = std::min(255, points - start);
    std::string data;
    for (int i = start; i < start + n; ++i) {
      std::string l = s.labels[static_cast<std::size_t>(i)];
      l.resize(8, ' ');
      data += l;
    }
    Record(e, params, k == 1 ? "LABELS" : "LABELS" + std::to_string(k), 1, ParamBody(-1, {8, n}, data));
  }
  if (s.trial_end > 0) {
    Record(e, params, "TRIAL", -3, std::string(1, '\0'));
    auto field = [&](long long v) {
      return i16(static_cast<int>(v & 0xffff)) + i16(static_cast<int>(v >> 16));
    };
    Record(e, params, "ACTUAL_START_FIELD", 3, ParamBody(2, {2}, field(s.first_frame)));
    Record(e, params, "ACTUAL_END_FIELD", 3, ParamBody(2, {2}, field(s.trial_end)));
  }
  Record(e, params, "ANALOG", -2, std::string(1, '\0'));
  Record(e, params, "USED", 2, count(s.analog_used >= 0 ? s.analog_used : s.analog_channels));
  Record(e, params, "RATE", 2, ParamBody(4, {}, f32(s.rate_hz * static_cast<float>(s.analog_per_frame))));
  if (s.analog_parameters && s.analog_channels > 0) {
    const int n = s.analog_channels;
    std::string labels, units, descriptions, scales, offsets;
    for (int c = 0; c < n; ++c) {
      std::string l = "CH" + std::to_string(c + 1);
      l.resize(6, ' ');
      labels += l;
      units += "V ";
      descriptions += "d" + std::to_string(c % 10);
      e.F32(scales, AnalogScale(c));
      e.U16(offsets, AnalogOffset(c));
    }
    Record(e, params, "LABELS", 2, ParamBody(-1, {6, n}, labels));
    Record(e, params, "UNITS", 2, ParamBody(-1, {2, n}, units));
    Record(e, params, "DESCRIPTIONS", 2, ParamBody(-1, {2, n}, descriptions));
    Record(e, params, "SCALE", 2, ParamBody(4, {n}, scales));
    Record(e, params, "OFFSET", 2, ParamBody(2, {n}, offsets));
    Record(e, params, "GEN_SCALE", 2, ParamBody(4, {}, f32(0.5f)));
    // Not interpreted by the reader: carried as it is.
    Record(e, params, "GAIN", 2,
           ParamBody(2, {n}, std::string(2 * static_cast<std::size_t>(n), '\1')));
  }
  const std::size_t param_blocks = (4 + params.size() + 2 + 511) / 512;
  const int data_block = static_cast<int>(2 + param_blocks);
  Record(e, params, "DATA_START", 1, ParamBody(2, {}, i16(data_block)));
  params += std::string(2, '\0');  // end: a record with no name

  std::string header;
  header += static_cast<char>(2);
  header += static_cast<char>(0x50);
  e.U16(header, s.header_points >= 0 ? s.header_points : points);
  e.U16(header, s.header_analog_words >= 0 ? s.header_analog_words : analog_words);
  e.U16(header, s.first_frame);
  e.U16(header, s.header_last >= 0 ? s.header_last : std::min(65535, s.first_frame + s.frames - 1));
  e.U16(header, 0);
  e.F32(header, scale);
  e.U16(header, data_block);
  e.U16(header, s.analog_per_frame);
  e.F32(header, s.rate_hz);
  header.resize(512, '\0');

  std::string file = header;
  file += static_cast<char>(1);
  file += static_cast<char>(0x50);
  file += static_cast<char>(param_blocks);
  file += static_cast<char>(s.proc == Proc::kIntel ? 84 : s.proc == Proc::kDec ? 85 : 86);
  file += params;
  file.resize(512 * (1 + param_blocks), '\0');
  for (int f = 0; f < s.frames; ++f) {
    for (int p = 0; p < points; ++p) {
      const RawSample r = s.sample(f, p);
      if (s.float_storage) {
        e.F32(file, r.x);
        e.F32(file, r.y);
        e.F32(file, r.z);
        e.F32(file, static_cast<float>(r.residual_word));
      } else {
        e.U16(file, static_cast<int>(r.x));
        e.U16(file, static_cast<int>(r.y));
        e.U16(file, static_cast<int>(r.z));
        e.U16(file, r.residual_word);
      }
    }
    // Analog samples that would be read as wild coordinates if not skipped.
    for (int a = 0; a < analog_words; ++a) {
      if (s.float_storage) {
        e.F32(file, static_cast<float>(AnalogValue(f, a)));
      } else {
        e.U16(file, AnalogValue(f, a));
      }
    }
  }
  file.resize((file.size() + 511) / 512 * 512, '\0');
  return file;
}

// Sample values exactly representable in either storage, and in VAX.
RawSample TestSample(int f, int p) {
  RawSample r;
  r.x = static_cast<float>(10 * f + p + 1);
  r.y = static_cast<float>(-3 * p - f - 2);
  r.z = static_cast<float>(100 + 7 * f);
  // Every fifth sample missing; others carry mask and residual bytes.
  r.residual_word = (f * 3 + p) % 5 == 4 ? -1 : ((p % 7 + 1) << 8 | ((f + 2 * p) & 0xff));
  return r;
}

void ExpectTestSamples(const LoadedMarkers& loaded, const BuildSpec& spec) {
  const MarkerTrajectories& t = loaded.trajectories;
  ASSERT_EQ(t.num_frames, spec.frames);
  ASSERT_EQ(t.num_markers(), static_cast<int>(spec.labels.size()));
  const double scale = std::abs(static_cast<double>(spec.scale));
  const double coordinate_scale = spec.float_storage ? 1.0 : scale;
  for (int f = 0; f < t.num_frames; ++f) {
    for (int p = 0; p < t.num_markers(); ++p) {
      const RawSample r = spec.sample(f, p);
      const std::size_t i = t.Offset(f, p);
      if (r.residual_word < 0) {
        EXPECT_FALSE(t.Present(f, p)) << f << " " << p;
        EXPECT_EQ(t.residual_m[i], -1.0f);
        EXPECT_EQ(t.camera_mask[i], 0);
        continue;
      }
      ASSERT_TRUE(t.Present(f, p)) << f << " " << p;
      EXPECT_EQ(t.At(f, p).x(), r.x * coordinate_scale / 1000.0) << f << " " << p;
      EXPECT_EQ(t.At(f, p).y(), r.y * coordinate_scale / 1000.0);
      EXPECT_EQ(t.At(f, p).z(), r.z * coordinate_scale / 1000.0);
      EXPECT_EQ(t.camera_mask[i], r.residual_word >> 8);
      EXPECT_EQ(t.residual_m[i], static_cast<float>((r.residual_word & 0xff) * scale / 1000.0));
    }
  }
}

// ------------------------------------------------------------ comparisons

void ExpectIdentical(const MarkerTrajectories& a, const MarkerTrajectories& b) {
  mocap::testing::ExpectIdenticalTrajectories(a, b, /*compare_up_axis=*/true);
  EXPECT_EQ(a.residual_m, b.residual_m);
  EXPECT_EQ(a.camera_mask, b.camera_mask);
}

// Random trajectories whose C3D form is exact: positions are floats in the
// file unit, residuals whole steps of 2^-4 of it (the writer's scale for
// them), masks of seven cameras, about 10% missing.
MarkerTrajectories ExactC3dTrajectories(std::uint32_t seed, int markers, int frames, double units_per_metre) {
  std::mt19937 rng(seed);
  std::vector<std::string> names;
  for (int m = 0; m < markers; ++m) names.push_back("M" + std::to_string(m));
  MarkerTrajectories t = MakeEmptyTrajectories(names, 120.0, frames);
  t.first_frame_number = 7;
  t.first_time_s = 6 / 120.0;
  std::uniform_real_distribution<float> coordinate(-3000.0f, 3000.0f);
  std::uniform_int_distribution<int> step(0, 255), mask(0, 127), chance(0, 9);
  const std::size_t n = t.positions_m.size();
  t.residual_m.resize(n);
  t.camera_mask.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (chance(rng) == 0) {
      t.residual_m[i] = -1.0f;
      t.camera_mask[i] = 0;
      continue;
    }
    for (int k = 0; k < 3; ++k) {
      const float v = coordinate(rng) / static_cast<float>(1000.0 / units_per_metre);
      t.positions_m[i][k] = static_cast<double>(v) / units_per_metre;
    }
    t.residual_m[i] = static_cast<float>(step(rng) * 0.0625 / units_per_metre);
    t.camera_mask[i] = static_cast<std::uint8_t>(mask(rng));
  }
  t.residual_m[0] = static_cast<float>(255 * 0.0625 / units_per_metre);  // the largest step
  t.positions_m[0] = {0.5, -0.25, 1.0};
  t.camera_mask[0] = 3;
  return t;
}

// ------------------------------------------------------------------ tests

TEST(C3dTest, VaxEncodingOfTheTestEncoderMatchesKnownBytes) {
  // VAX F 1.0 is 0x4080 0x0000 (word order high first, each little-endian).
  EXPECT_EQ(VaxBytes(1.0f), (std::array<unsigned char, 4>{0x80, 0x40, 0x00, 0x00}));
  // -2.5 = -0.101b x 2^2: sign, exponent 130, fraction .01.
  EXPECT_EQ(VaxBytes(-2.5f), (std::array<unsigned char, 4>{0x20, 0xc1, 0x00, 0x00}));
}

// A file of `frames` frames with two analog channels sampled three times a
// frame, in `proc`'s byte order and the given storage.
BuildSpec ProcessorSpec(Proc proc, bool float_storage, int frames) {
  BuildSpec spec;
  spec.proc = proc;
  spec.float_storage = float_storage;
  spec.scale = float_storage ? -0.25f : 0.5f;
  spec.frames = frames;
  spec.sample = TestSample;
  spec.analog_channels = 2;
  spec.analog_per_frame = 3;
  return spec;
}

TEST(C3dTest, ReadsEveryProcessorAndStorage) {
  for (Proc proc : {Proc::kIntel, Proc::kDec, Proc::kMips}) {
    for (bool float_storage : {true, false}) {
      const BuildSpec spec = ProcessorSpec(proc, float_storage, 6);
      const std::string bytes = BuildC3d(spec);
      auto loaded = ParseC3d(bytes, "built.c3d");
      ASSERT_TRUE(loaded.ok()) << loaded.status();
      SCOPED_TRACE(loaded->processor + " " + loaded->storage);
      EXPECT_EQ(loaded->processor, proc == Proc::kIntel ? "Intel" : proc == Proc::kDec ? "DEC" : "MIPS");
      EXPECT_EQ(loaded->storage, float_storage ? "float" : "integer");
      EXPECT_EQ(loaded->analog_channels, 2);
      EXPECT_EQ(loaded->length_unit, "mm");
      EXPECT_TRUE(loaded->warnings.empty()) << loaded->warnings.front();
      EXPECT_EQ(loaded->trajectories.frame_rate_hz, 100.0);
      EXPECT_EQ(loaded->trajectories.marker_names, spec.labels);
      EXPECT_EQ(loaded->trajectories.up_axis, Axis::kZ);
      ExpectTestSamples(*loaded, spec);
    }
  }
}

TEST(C3dTest, DecFloatsDecodeToKnownValues) {
  BuildSpec spec;
  spec.proc = Proc::kDec;
  spec.frames = 1;
  spec.labels = {"P"};
  spec.sample = [](int, int) { return RawSample{1.0f, -2.5f, 1000.125f, 0}; };
  auto loaded = ParseC3d(BuildC3d(spec), "dec.c3d");
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(loaded->trajectories.At(0, 0), Eigen::Vector3d(0.001, -0.0025, 1.000125));
  EXPECT_EQ(loaded->trajectories.frame_rate_hz, 100.0);  // the header and POINT:RATE are VAX too
}

TEST(C3dTest, AnalogSamplesAreSkippedEvenWhenTheHeaderMiscountsThem) {
  BuildSpec spec;
  spec.sample = TestSample;
  spec.frames = 8;
  spec.analog_channels = 3;
  spec.analog_per_frame = 4;
  spec.header_analog_words = 0;  // header word 3 forgets the analog data
  auto loaded = ParseC3d(BuildC3d(spec), "analog.c3d");
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  ExpectTestSamples(*loaded, spec);
  EXPECT_EQ(loaded->analog_channels, 3);
  ASSERT_FALSE(loaded->warnings.empty());
  EXPECT_THAT(loaded->warnings.front(), HasSubstr("analog"));
}

void ExpectSameAnalog(const C3dAnalog& a, const C3dAnalog& b) {
  EXPECT_EQ(a.rate_hz, b.rate_hz);
  EXPECT_EQ(a.samples_per_frame, b.samples_per_frame);
  EXPECT_EQ(a.gen_scale, b.gen_scale);
  EXPECT_EQ(a.labels, b.labels);
  EXPECT_EQ(a.descriptions, b.descriptions);
  EXPECT_EQ(a.units, b.units);
  EXPECT_EQ(a.scale, b.scale);
  EXPECT_EQ(a.offset, b.offset);
  ASSERT_EQ(a.raw.size(), b.raw.size());
  for (std::size_t i = 0; i < a.raw.size(); ++i) {
    ASSERT_TRUE(mocap::testing::SameDouble(a.raw[i], b.raw[i]))
        << i << ": " << a.raw[i] << " " << b.raw[i];
  }
}

void ExpectSameParameters(const std::vector<C3dParameter>& a, const std::vector<C3dParameter>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    SCOPED_TRACE(a[i].group + ":" + a[i].name);
    EXPECT_EQ(a[i].group, b[i].group);
    EXPECT_EQ(a[i].name, b[i].name);
    EXPECT_EQ(a[i].type, b[i].type);
    EXPECT_EQ(a[i].dims, b[i].dims);
    EXPECT_EQ(a[i].data, b[i].data);
    EXPECT_EQ(a[i].description, b[i].description);
  }
}

TEST(C3dTest, AnalogChannelsAreKeptInEveryProcessorAndStorage) {
  for (Proc proc : {Proc::kIntel, Proc::kDec, Proc::kMips}) {
    for (bool float_storage : {true, false}) {
      BuildSpec spec = ProcessorSpec(proc, float_storage, 5);
      spec.analog_parameters = true;
      auto loaded = ParseC3d(BuildC3d(spec), "analog.c3d");
      ASSERT_TRUE(loaded.ok()) << loaded.status();
      SCOPED_TRACE(loaded->processor + " " + loaded->storage);
      EXPECT_TRUE(loaded->warnings.empty()) << loaded->warnings.front();
      ExpectTestSamples(*loaded, spec);
      const C3dAnalog& a = loaded->analog;
      ASSERT_EQ(a.num_channels(), 2);
      EXPECT_EQ(a.samples_per_frame, 3);
      EXPECT_EQ(a.rate_hz, 300.0);
      EXPECT_EQ(a.labels, (std::vector<std::string>{"CH1", "CH2"}));
      EXPECT_EQ(a.units, (std::vector<std::string>{"V", "V"}));
      EXPECT_EQ(a.descriptions, (std::vector<std::string>{"d0", "d1"}));
      EXPECT_EQ(a.scale, (std::vector<float>{AnalogScale(0), AnalogScale(1)}));
      EXPECT_EQ(a.offset, (std::vector<int>{AnalogOffset(0), AnalogOffset(1)}));
      EXPECT_EQ(a.gen_scale, 0.5f);
      ASSERT_EQ(a.raw.size(), 5u * 3 * 2);
      for (int f = 0; f < 5; ++f) {
        for (int sample = 0; sample < 3; ++sample) {
          for (int c = 0; c < 2; ++c) {
            const int word = sample * 2 + c;
            EXPECT_EQ(a.raw[static_cast<std::size_t>(f * 6 + word)], AnalogValue(f, word));
            EXPECT_DOUBLE_EQ(a.Value(f, sample, c), (AnalogValue(f, word) - AnalogOffset(c)) *
                                                        double{AnalogScale(c)} * 0.5);
          }
        }
      }
      // The parameter the reader does not interpret is kept, as Intel.
      ASSERT_EQ(loaded->c3d_parameters.size(), 1u);
      EXPECT_EQ(loaded->c3d_parameters[0].name, "GAIN");
      EXPECT_EQ(loaded->c3d_parameters[0].data, std::string(4, '\1'));

      // Written (Intel floats) and read again: the same numbers.
      C3dWriteOptions options;
      options.analog = &loaded->analog;
      options.parameters = &loaded->c3d_parameters;
      auto bytes = FormatC3d(loaded->trajectories, options);
      ASSERT_TRUE(bytes.ok()) << bytes.status();
      auto back = ParseC3d(*bytes, "back.c3d");
      ASSERT_TRUE(back.ok()) << back.status();
      EXPECT_TRUE(back->warnings.empty()) << back->warnings.front();
      EXPECT_EQ(back->analog_channels, 2);
      ExpectSameAnalog(loaded->analog, back->analog);
      ExpectSameParameters(loaded->c3d_parameters, back->c3d_parameters);
      ExpectIdentical(loaded->trajectories, back->trajectories);
    }
  }
}

TEST(C3dTest, AnalogChannelsRoundTripThroughTheWriter) {
  std::mt19937 rng(17);
  std::uniform_real_distribution<float> volts(-10.0f, 10.0f);
  for (const auto& [channels, per_frame] : {std::pair{3, 4}, std::pair{300, 1}}) {
    SCOPED_TRACE(std::to_string(channels) + " channels");
    const MarkerTrajectories t = ExactC3dTrajectories(8, 5, 9, 1000.0);
    C3dAnalog analog;
    analog.samples_per_frame = per_frame;
    analog.rate_hz = 120.0 * per_frame;
    analog.gen_scale = 0.125f;
    for (int c = 0; c < channels; ++c) {
      analog.labels.push_back("EMG" + std::to_string(c));
      analog.descriptions.push_back(c % 2 ? "muscle " + std::to_string(c) : "");
      analog.units.push_back(c % 3 ? "mV" : "N");
      analog.scale.push_back(volts(rng));
      analog.offset.push_back(c - 100);
    }
    analog.raw.resize(static_cast<std::size_t>(t.num_frames * per_frame * channels));
    for (float& v : analog.raw) v = volts(rng);
    C3dWriteOptions options;
    options.analog = &analog;
    auto bytes = FormatC3d(t, options);
    ASSERT_TRUE(bytes.ok()) << bytes.status();
    auto back = ParseC3d(*bytes, "analog.c3d");
    ASSERT_TRUE(back.ok()) << back.status();
    EXPECT_TRUE(back->warnings.empty()) << back->warnings.front();
    EXPECT_EQ(back->analog_channels, channels);
    ExpectSameAnalog(analog, back->analog);
    ExpectIdentical(t, back->trajectories);
    EXPECT_TRUE(back->c3d_parameters.empty());
  }
  // What C3D cannot hold is refused.
  const MarkerTrajectories t = ExactC3dTrajectories(8, 2, 3, 1000.0);
  C3dAnalog bad;
  bad.labels = {"a"};
  bad.descriptions = {""};
  bad.units = {""};
  bad.scale = {1.0f};
  bad.offset = {0};
  bad.samples_per_frame = 2;
  bad.raw.resize(5);  // 3 frames x 2 samples
  C3dWriteOptions options;
  options.analog = &bad;
  EXPECT_THAT(FormatC3d(t, options).status().message(), HasSubstr("5 samples for 3 frames"));
  bad.raw.resize(6);
  bad.offset = {70000};
  EXPECT_THAT(FormatC3d(t, options).status().message(), HasSubstr("does not fit 16 bits"));
}

TEST(C3dTest, AnalogDataOfAnUnderstoodLayoutOnlyAreKept) {
  // ANALOG:USED (50) does not divide the 12 analog words of each frame.
  BuildSpec spec;
  spec.sample = TestSample;
  spec.analog_channels = 3;
  spec.analog_per_frame = 4;
  spec.analog_used = 50;
  auto loaded = ParseC3d(BuildC3d(spec), "odd.c3d");
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  ExpectTestSamples(*loaded, spec);
  EXPECT_EQ(loaded->analog_channels, 50);
  EXPECT_EQ(loaded->analog.num_channels(), 0);
  ASSERT_FALSE(loaded->warnings.empty());
  EXPECT_THAT(loaded->warnings.back(), HasSubstr("the analog data are read past, not kept"));
  // Converting says that they are lost.
  const std::filesystem::path dir = mocap::testing::ScratchDir("c3d_odd_analog_test");
  auto written = WriteMarkerFile(*loaded, dir / "copy.c3d", LengthUnit::kMillimetre);
  ASSERT_TRUE(written.ok()) << written.status();
  ASSERT_EQ(written->size(), 1u);
  EXPECT_THAT(written->front(), HasSubstr("50 analog channels not written"));
  // And to TRC: the channels, residuals and camera masks.
  auto trc = WriteMarkerFile(*loaded, dir / "copy.trc", LengthUnit::kMillimetre);
  ASSERT_TRUE(trc.ok()) << trc.status();
  ASSERT_EQ(trc->size(), 2u) << ::testing::PrintToString(*trc);
  EXPECT_THAT(
      (*trc)[0],
      HasSubstr("copy.trc: 50 analog channels not written: TRC holds marker positions only"));
  EXPECT_THAT((*trc)[1], HasSubstr("residuals and camera masks not written"));
  std::filesystem::remove_all(dir);
}

TEST(C3dTest, CountsPastSixteenBitsAreRefused) {
  // A float POINT:USED or ANALOG:USED can claim any count; a file of no
  // frames would still have had to name every point.
  for (long long points : {70000LL, 2000000000LL}) {
    BuildSpec spec;
    spec.sample = TestSample;
    spec.frames = 0;
    spec.point_used = points;
    spec.used_as_float = true;
    auto loaded = ParseC3d(BuildC3d(spec), "points.c3d");
    ASSERT_FALSE(loaded.ok()) << points << " points read";
    EXPECT_THAT(loaded.status().message(), HasSubstr("points.c3d: parameter POINT:USED (byte"));
    EXPECT_THAT(loaded.status().message(),
                HasSubstr(std::to_string(points) + " points: more than C3D holds (65535)"));
  }
  BuildSpec spec;
  spec.sample = TestSample;
  spec.frames = 0;
  spec.analog_used = 2000000000;
  spec.analog_per_frame = 1;
  spec.used_as_float = true;
  auto loaded = ParseC3d(BuildC3d(spec), "analog.c3d");
  ASSERT_FALSE(loaded.ok());
  EXPECT_THAT(loaded.status().message(), HasSubstr("analog.c3d: parameter ANALOG:USED (byte"));
}

TEST(C3dTest, LabelsContinueInLabels2PastTwoHundredFiftyFive) {
  BuildSpec spec;
  spec.labels.clear();
  for (int i = 0; i < 300; ++i) spec.labels.push_back("L" + std::to_string(i));
  spec.frames = 2;
  spec.sample = TestSample;
  auto loaded = ParseC3d(BuildC3d(spec), "many.c3d");
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(loaded->trajectories.marker_names, spec.labels);
  ExpectTestSamples(*loaded, spec);

  // And our writer, read back.
  MarkerTrajectories t = ExactC3dTrajectories(3, 600, 3, 1000.0);
  auto bytes = FormatC3d(t);
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  auto back = ParseC3d(*bytes, "written.c3d");
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_TRUE(back->warnings.empty());
  ExpectIdentical(t, back->trajectories);
}

TEST(C3dTest, MoreThan65535FramesRoundTripThroughPointFrames) {
  MarkerTrajectories t = ExactC3dTrajectories(4, 1, 70000, 1000.0);
  auto bytes = FormatC3d(t);
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  auto back = ParseC3d(*bytes, "long.c3d");
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_TRUE(back->warnings.empty()) << back->warnings.front();
  ExpectIdentical(t, back->trajectories);

  // A float POINT:FRAMES from another writer.
  BuildSpec spec;
  spec.labels = {"P"};
  spec.frames = 66000;
  spec.point_frames_float = true;
  spec.sample = [](int f, int) { return RawSample{static_cast<float>(f), 1, 2, 0}; };
  auto built = ParseC3d(BuildC3d(spec), "float_frames.c3d");
  ASSERT_TRUE(built.ok()) << built.status();
  EXPECT_EQ(built->trajectories.num_frames, 66000);
  EXPECT_EQ(built->trajectories.At(65999, 0).x(), 65999 / 1000.0);
}

TEST(C3dTest, TrialFieldsCountFramesPastASaturatedPointFrames) {
  BuildSpec spec;
  spec.labels = {"P"};
  spec.frames = 70000;
  spec.point_frames = 65535;  // a 16-bit POINT:FRAMES, saturated
  spec.trial_end = 70000;
  spec.sample = [](int f, int) { return RawSample{static_cast<float>(f), 1, 2, 0}; };
  auto loaded = ParseC3d(BuildC3d(spec), "trial.c3d");
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(loaded->trajectories.num_frames, 70000);
  EXPECT_TRUE(loaded->warnings.empty()) << loaded->warnings.front();
  EXPECT_EQ(loaded->trajectories.At(69999, 0).x(), 69999 / 1000.0);
}

TEST(C3dTest, HeaderPointCountThatDoesNotFitTheDataLosesToPointUsed) {
  BuildSpec spec;
  spec.frames = 6;
  spec.header_points = 2;  // POINT:USED (3) is right
  spec.sample = TestSample;
  auto loaded = ParseC3d(BuildC3d(spec), "points.c3d");
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  ExpectTestSamples(*loaded, spec);
  ASSERT_EQ(loaded->warnings.size(), 1u);
  EXPECT_THAT(loaded->warnings[0], HasSubstr("header says 2 points, POINT:USED 3; using 3"));

  // Repeated and blank labels still give unique names.
  spec.header_points = -1;
  spec.labels = {"A", "A", " ", "A_2"};
  auto renamed = ParseC3d(BuildC3d(spec), "labels.c3d");
  ASSERT_TRUE(renamed.ok()) << renamed.status();
  EXPECT_EQ(renamed->trajectories.marker_names, (std::vector<std::string>{"A", "A_2", "point_3", "A_2_2"}));
  EXPECT_THAT(renamed->warnings.back(), HasSubstr("repeats"));
}

TEST(C3dTest, WithoutAFrameCountReadsToTheEndOfTheFile) {
  BuildSpec spec;
  spec.labels = {"P", "Q"};
  spec.frames = 40;  // 1280 bytes of data, padded with zeros to 1536
  spec.header_last = 65535;
  spec.point_frames = -2;
  spec.sample = TestSample;
  auto loaded = ParseC3d(BuildC3d(spec), "open_ended.c3d");
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  // The 8 all-zero "frames" of block padding are not data.
  ExpectTestSamples(*loaded, spec);
  ASSERT_EQ(loaded->warnings.size(), 1u);
  EXPECT_THAT(loaded->warnings.front(), HasSubstr("read 40 frames to the end of the file"));
}

TEST(C3dTest, HeaderFrameRangeDisagreeingWithPointFramesWarns) {
  BuildSpec spec;
  spec.frames = 5;
  spec.header_last = 20;
  spec.sample = TestSample;
  auto loaded = ParseC3d(BuildC3d(spec), "disagree.c3d");
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(loaded->trajectories.num_frames, 5);
  ASSERT_EQ(loaded->warnings.size(), 1u);
  EXPECT_THAT(loaded->warnings[0], HasSubstr("POINT:FRAMES 5"));
  ExpectTestSamples(*loaded, spec);

  // Frames declared but not in the file: the complete ones, with a warning.
  spec.point_frames = 30;
  spec.header_last = -1;
  auto short_file = ParseC3d(BuildC3d(spec), "short.c3d");
  ASSERT_TRUE(short_file.ok()) << short_file.status();
  EXPECT_EQ(short_file->trajectories.num_frames, 5);  // not the zeros padding the block
  bool said = false;
  for (const std::string& w : short_file->warnings) said |= w.find("of 30 frames") != std::string::npos;
  EXPECT_TRUE(said);
}

TEST(C3dTest, EveryTruncationGivesAnErrorOrAPrefix) {
  BuildSpec spec;
  spec.frames = 7;
  spec.sample = TestSample;
  spec.analog_channels = 1;
  spec.analog_per_frame = 2;
  MarkerTrajectories written = ExactC3dTrajectories(5, 3, 9, 1000.0);
  for (const std::string& full : {BuildC3d(spec), FormatC3d(written).value()}) {
    auto whole = ParseC3d(full, "whole.c3d");
    ASSERT_TRUE(whole.ok()) << whole.status();
    const MarkerTrajectories& w = whole->trajectories;
    int errors = 0, prefixes = 0;
    for (std::size_t length = 0; length < full.size(); ++length) {
      auto cut = ParseC3d(std::string_view(full).substr(0, length), "cut.c3d");
      if (!cut.ok()) {
        ++errors;
        EXPECT_THAT(cut.status().message(), HasSubstr("cut.c3d: ")) << length;
        continue;
      }
      ++prefixes;
      const MarkerTrajectories& c = cut->trajectories;
      ASSERT_LE(c.num_frames, w.num_frames) << length;
      ASSERT_EQ(c.marker_names, w.marker_names) << length;
      for (std::size_t i = 0; i < c.positions_m.size(); ++i) {
        for (int k = 0; k < 3; ++k) {
          ASSERT_TRUE(mocap::testing::SameDouble(c.positions_m[i][k], w.positions_m[i][k])) << length;
        }
        ASSERT_EQ(c.residual_m[i], w.residual_m[i]);
      }
      if (c.num_frames < w.num_frames) {
        EXPECT_FALSE(cut->warnings.empty()) << length;
      }
    }
    EXPECT_GT(errors, 0);
    EXPECT_GT(prefixes, 0);
  }
}

TEST(C3dTest, ErrorsNameTheFileAndWhere) {
  BuildSpec spec;
  spec.sample = TestSample;
  std::string bytes = BuildC3d(spec);

  auto short_file = ParseC3d(bytes.substr(0, 100), "tiny.c3d");
  ASSERT_FALSE(short_file.ok());
  EXPECT_EQ(short_file.status().code(), ErrorCode::kParseError);
  EXPECT_THAT(short_file.status().message(), HasSubstr("tiny.c3d: byte 0: file too short"));

  std::string not_c3d = bytes;
  not_c3d[1] = 'x';
  EXPECT_THAT(ParseC3d(not_c3d, "a.c3d").status().message(), HasSubstr("a.c3d: byte 1: not a C3D file"));

  std::string processor = bytes;
  processor[512 + 3] = 99;
  EXPECT_THAT(ParseC3d(processor, "b.c3d").status().message(),
              HasSubstr("b.c3d: byte 515: unknown processor type 99"));

  spec.units = "furlong";
  EXPECT_THAT(ParseC3d(BuildC3d(spec), "c.c3d").status().message(),
              HasSubstr("c.c3d: parameter POINT:UNITS (byte"));

  BuildSpec no_data = spec;
  no_data.units = "mm";
  no_data.frames = 3;
  std::string header_only = BuildC3d(no_data);
  header_only.resize(header_only.size() - 512);  // the only data block gone
  auto empty = ParseC3d(header_only, "d.c3d");
  ASSERT_FALSE(empty.ok());
  EXPECT_THAT(empty.status().message(), HasSubstr("no complete frame"));
}

TEST(C3dTest, UnitsAndUpAxisComeFromTheParameters) {
  struct Case {
    const char* units;
    double units_per_metre;
    const char* y_screen;
    Axis up;
  };
  for (const Case& c : {Case{"m", 1.0, "+Y", Axis::kY}, Case{"cm", 100.0, "+Z", Axis::kZ},
                        Case{"mm", 1000.0, "", Axis::kZ}, Case{"mm", 1000.0, "+X", Axis::kX}}) {
    BuildSpec spec;
    spec.units = c.units;
    spec.y_screen = c.y_screen;
    spec.frames = 1;
    spec.labels = {"P"};
    spec.sample = [](int, int) { return RawSample{1.5f, 2.0f, -4.0f, 0}; };
    auto loaded = ParseC3d(BuildC3d(spec), "u.c3d");
    ASSERT_TRUE(loaded.ok()) << loaded.status();
    EXPECT_EQ(loaded->length_unit, c.units);
    EXPECT_EQ(loaded->trajectories.up_axis, c.up) << c.y_screen;
    EXPECT_EQ(loaded->trajectories.At(0, 0).x(), 1.5 / c.units_per_metre);
  }
}

TEST(C3dTest, WriteThenReadIsIdenticalForFloatRepresentableData) {
  for (double units_per_metre : {1000.0, 100.0, 1.0}) {
    const LengthUnit unit = units_per_metre == 1000.0  ? LengthUnit::kMillimetre
                            : units_per_metre == 100.0 ? LengthUnit::kCentimetre
                                                       : LengthUnit::kMetre;
    for (Axis up : {Axis::kX, Axis::kY, Axis::kZ}) {
      MarkerTrajectories t = ExactC3dTrajectories(11 + static_cast<int>(up), 17, 50, units_per_metre);
      t.up_axis = up;
      auto bytes = FormatC3d(t, {unit});
      ASSERT_TRUE(bytes.ok()) << bytes.status();
      EXPECT_EQ(bytes->size() % 512, 0u);
      auto back = ParseC3d(*bytes, "rt.c3d");
      ASSERT_TRUE(back.ok()) << back.status();
      EXPECT_TRUE(back->warnings.empty()) << back->warnings.front();
      EXPECT_EQ(back->length_unit, LengthUnitName(unit));
      EXPECT_EQ(back->processor, "Intel");
      EXPECT_EQ(back->storage, "float");
      ExpectIdentical(t, back->trajectories);
    }
  }
}

TEST(C3dTest, WritingAnyTrajectoryIsStableAfterOneRoundTrip) {
  std::mt19937 rng(21);
  std::normal_distribution<double> coordinate(0.0, 1.0);
  std::uniform_real_distribution<float> residual(0.0f, 0.004f);
  MarkerTrajectories t = MakeEmptyTrajectories({"a", "b", "c", "d"}, 119.88012, 30);
  t.first_time_s = 0.0;
  t.residual_m.resize(t.positions_m.size());
  t.camera_mask.resize(t.positions_m.size());
  for (std::size_t i = 0; i < t.positions_m.size(); ++i) {
    t.positions_m[i] = {coordinate(rng), coordinate(rng), coordinate(rng)};
    t.residual_m[i] = residual(rng);
    t.camera_mask[i] = static_cast<std::uint8_t>(i % 200);  // bit 7 is dropped
  }
  auto once = ParseC3d(FormatC3d(t).value(), "once.c3d");
  ASSERT_TRUE(once.ok()) << once.status();
  const MarkerTrajectories& a = once->trajectories;
  EXPECT_EQ(a.frame_rate_hz, static_cast<double>(static_cast<float>(119.88012)));
  for (std::size_t i = 0; i < t.positions_m.size(); ++i) {
    // float32 in mm: within half a float ulp (relative 2^-24).
    EXPECT_LE((a.positions_m[i] - t.positions_m[i]).cwiseAbs().maxCoeff(),
              t.positions_m[i].cwiseAbs().maxCoeff() * 6e-8);
    EXPECT_EQ(a.camera_mask[i], t.camera_mask[i] & 0x7f);
    // Residual steps: the largest residual / 255 rounded up to a power of 2.
    EXPECT_NEAR(a.residual_m[i], t.residual_m[i], 0.5 * 0.004 / 255 * 2 + 1e-9);
  }
  auto twice = ParseC3d(FormatC3d(a).value(), "twice.c3d");
  ASSERT_TRUE(twice.ok());
  ExpectIdentical(a, twice->trajectories);
}

TEST(C3dTest, WriterRejectsWhatC3dCannotHold) {
  MarkerTrajectories t = MakeEmptyTrajectories({"a"}, 100.0, 1);
  EXPECT_EQ(FormatC3d(t, {LengthUnit::kInch}).status().code(), ErrorCode::kInvalidArgument);
  t.marker_names = {"a "};
  EXPECT_THAT(FormatC3d(t).status().message(), HasSubstr("blanks"));
  t.marker_names = {"a"};
  t.first_frame_number = 70000;
  EXPECT_THAT(FormatC3d(t).status().message(), HasSubstr("first frame"));
  t.first_frame_number = 1;
  t.positions_m[0] = {1e300, 0, 0};
  EXPECT_THAT(FormatC3d(t).status().message(), HasSubstr("too large"));
  t.positions_m.clear();  // sizes must match
  EXPECT_EQ(FormatC3d(t).status().code(), ErrorCode::kInvalidArgument);
  // Missing samples and empty residual/mask vectors are fine.
  MarkerTrajectories empty = MakeEmptyTrajectories({"a", "b"}, 50.0, 3);
  auto back = ParseC3d(FormatC3d(empty).value(), "empty.c3d");
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->trajectories.num_frames, 3);
  EXPECT_FALSE(back->trajectories.Present(2, 1));
  EXPECT_EQ(back->trajectories.residual_m, std::vector<float>(6, -1.0f));
}

// ------------------------------------------------------------- real files

TEST(C3dTest, ReadsWalking2) {
  MOCAP_SHARED_DATA_OR_SKIP(path, "opensim/walking2.c3d");
  const auto start = std::chrono::steady_clock::now();
  auto loaded = ReadC3d(path);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  std::printf("walking2.c3d read in %.1f ms\n", ms);
  const MarkerTrajectories& t = loaded->trajectories;
  // MANIFEST: Vicon Nexus, 44 points, 250 Hz, 1249 frames.
  EXPECT_EQ(t.num_markers(), 44);
  EXPECT_EQ(t.frame_rate_hz, 250.0);
  EXPECT_EQ(t.num_frames, 1249);
  EXPECT_EQ(t.first_frame_number, 1);
  EXPECT_EQ(t.first_time_s, 0.0);
  EXPECT_EQ(t.up_axis, Axis::kZ);  // X_SCREEN +X, Y_SCREEN +Z
  EXPECT_EQ(loaded->processor, "Intel");
  EXPECT_EQ(loaded->storage, "float");
  EXPECT_EQ(loaded->length_unit, "mm");
  EXPECT_EQ(loaded->analog_channels, 12);  // two force plates at 2000 Hz, 8 per frame
  EXPECT_TRUE(loaded->warnings.empty()) << loaded->warnings.front();
  EXPECT_EQ(t.marker_names.front(), "RTH1");
  EXPECT_EQ(t.marker_names.back(), "RKJC");
  int present = 0;
  for (int f = 0; f < t.num_frames; ++f) {
    for (int m = 0; m < t.num_markers(); ++m) present += t.Present(f, m);
  }
  EXPECT_EQ(present, 27389);  // residual >= 0 in 27389 of 54956 samples
  // RTH1 at frame index 600, as the floats in the file (mm).
  EXPECT_EQ(t.At(600, 0), Eigen::Vector3d(-32.21225357055664, 353.0517578125, 871.8483276367188) / 1000.0);
  EXPECT_FALSE(t.Present(0, 0));
}

TEST(C3dTest, Walking2AnalogChannelsSurviveC3dToC3d) {
  MOCAP_SHARED_DATA_OR_SKIP(path, "opensim/walking2.c3d");
  auto loaded = ReadC3d(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  // Two force plates: Fx1 .. Mz2 at 2000 Hz, 8 samples a frame.
  const C3dAnalog& a = loaded->analog;
  ASSERT_EQ(a.num_channels(), 12);
  EXPECT_EQ(a.samples_per_frame, 8);
  EXPECT_EQ(a.rate_hz, 2000.0);
  EXPECT_EQ(a.labels.front(), "Fx1");
  EXPECT_EQ(a.units[2], "N");
  EXPECT_EQ(a.units[3], "Nmm");
  EXPECT_EQ(a.raw.size(), 1249u * 8 * 12);
  double largest_fz = 0;
  for (int f = 0; f < 1249; ++f) largest_fz = std::max(largest_fz, std::abs(a.Value(f, 0, 2)));
  EXPECT_GT(largest_fz, 100.0);  // someone stands on plate 1 (newtons)
  bool force_plates = false;
  for (const C3dParameter& p : loaded->c3d_parameters)
    force_plates |= p.group == "FORCE_PLATFORM" && p.name == "CORNERS";
  EXPECT_TRUE(force_plates);

  const std::filesystem::path dir = mocap::testing::ScratchDir("c3d_walking2_analog_test");
  auto written = WriteMarkerFile(*loaded, dir / "copy.c3d", LengthUnit::kMillimetre);
  ASSERT_TRUE(written.ok()) << written.status();
  EXPECT_TRUE(written->empty()) << written->front();
  auto copy = ReadC3d(dir / "copy.c3d");
  ASSERT_TRUE(copy.ok()) << copy.status();
  EXPECT_TRUE(copy->warnings.empty()) << copy->warnings.front();
  EXPECT_EQ(copy->analog_channels, 12);
  ExpectSameAnalog(loaded->analog, copy->analog);
  ExpectSameParameters(loaded->c3d_parameters, copy->c3d_parameters);
  ExpectIdentical(loaded->trajectories, copy->trajectories);

  // To TRC the analog channels and parameters are lost: said (the file's
  // residuals are all 0 and it names no cameras, so nothing else is lost).
  auto trc = WriteMarkerFile(*loaded, dir / "copy.trc", LengthUnit::kMillimetre);
  ASSERT_TRUE(trc.ok()) << trc.status();
  ASSERT_EQ(trc->size(), 2u) << ::testing::PrintToString(*trc);
  EXPECT_THAT((*trc)[0],
              HasSubstr("12 analog channels (Fx1, Fy1, Fz1, Mx1, My1, Mz1, ...) not written"));
  EXPECT_THAT((*trc)[1],
              HasSubstr("39 C3D parameters (TRIAL, SUBJECTS, POINT, ANALOG, FORCE_PLATFORM,"));
  std::filesystem::remove_all(dir);
}

// OpenSim's C3DFileAdapter wrote std_walking2_markers.trc from this file:
// same lab axes and millimetres, markers in label order, missing samples
// NaN, and (its test's downsampling) every 10th frame plus the last, with
// times i/250 s. Values are printed with 5 significant digits, so each must
// lie within half a unit of the 5th digit of the float in the C3D; OpenSim
// passed them through float arithmetic first, which adds up to 2 float ulps.
TEST(C3dTest, Walking2AgreesWithOpenSimsConversion) {
  MOCAP_SHARED_DATA_OR_SKIP(c3d_path, "opensim/walking2.c3d");
  MOCAP_SHARED_DATA_OR_SKIP(trc_path, "opensim/std_walking2_markers.trc");
  auto c3d = ReadC3d(c3d_path);
  auto trc = ReadTrc(trc_path);
  ASSERT_TRUE(c3d.ok()) << c3d.status();
  ASSERT_TRUE(trc.ok()) << trc.status();
  const MarkerTrajectories& c = c3d->trajectories;
  const MarkerTrajectories& r = trc->trajectories;
  EXPECT_EQ(r.marker_names, c.marker_names);
  ASSERT_EQ(r.num_frames, 126);
  EXPECT_EQ(r.frame_rate_hz, 250.0);  // the header keeps the original rate...
  bool time_warning = false;          // ...which the Time column contradicts
  for (const std::string& w : trc->warnings) time_warning |= w.find("row 2 has time 0.04") != std::string::npos;
  EXPECT_TRUE(time_warning);
  double worst_ratio = 0, worst_mm = 0;
  int compared = 0;
  for (int row = 0; row < r.num_frames; ++row) {
    const double time_s = trc->frame_times_s[static_cast<std::size_t>(row)];
    const int frame = static_cast<int>(std::lround(time_s * 250.0));
    EXPECT_EQ(frame, row == 125 ? 1248 : 10 * row);
    for (int m = 0; m < r.num_markers(); ++m) {
      const int cm = c.FindMarker(r.marker_names[static_cast<std::size_t>(m)]);
      ASSERT_GE(cm, 0);
      ASSERT_EQ(r.Present(row, m), c.Present(frame, cm)) << "row " << row << " " << r.marker_names[m];
      if (!r.Present(row, m)) continue;
      for (int k = 0; k < 3; ++k) {
        const double file_mm = c.At(frame, cm)[k] * 1000.0;
        const double printed_mm = r.At(row, m)[k] * 1000.0;
        const double half_digit = 0.5 * std::pow(10.0, std::floor(std::log10(std::abs(file_mm))) - 4);
        const double ulp = std::ldexp(1.0, std::ilogb(file_mm) - 23);
        const double d = std::abs(printed_mm - file_mm);
        worst_mm = std::max(worst_mm, d);
        worst_ratio = std::max(worst_ratio, d / half_digit);
        EXPECT_LE(d, half_digit + 2 * ulp) << r.marker_names[m] << " row " << row << " axis " << k;
        ++compared;
      }
    }
  }
  EXPECT_EQ(compared, 8205);
  std::printf("walking2: %d coordinates agree; worst %.4f mm = %.4f x half the 5th significant digit\n",
              compared, worst_mm, worst_ratio);
}

}  // namespace
}  // namespace mocap::reconstruct
