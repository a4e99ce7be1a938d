#include "mocap/core/bvh.h"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "mocap/core/euler.h"
#include "mocap/core/text.h"

namespace mocap {
namespace {

using text::EqualsIgnoreCase;
using text::LineReader;
using text::Quote;

// A hierarchy token and the line it stands on (1-based).
struct Token {
  std::string_view text;
  int line = 0;
};

// The hierarchy as a token stream: BVH writers break lines in different
// places (a brace on its own line or beside a name, CHANNELS names wrapped),
// so the grammar is read over tokens, not lines. Braces are tokens of their
// own even when glued to a word ("Hips{"). Lines are pulled lazily so that the
// frame rows after the MOTION header can be read line by line from the same
// LineReader.
class Tokenizer {
 public:
  explicit Tokenizer(LineReader* lines) : lines_(lines) {}

  // False at end of text.
  bool Next(Token* token) {
    if (!Fill()) return false;
    *token = pending_[next_++];
    return true;
  }
  bool Peek(Token* token) {
    if (!Fill()) return false;
    *token = pending_[next_];
    return true;
  }
  // Tokens left on the line of the token last returned (without reading on).
  bool LineHasMore(Token* token) const {
    if (next_ >= pending_.size()) return false;
    *token = pending_[next_];
    return true;
  }
  // Line for "unexpected end of file" errors: the last line of the text.
  int line() const { return lines_->line_number(); }

 private:
  bool Fill() {
    while (next_ >= pending_.size()) {
      std::string_view line;
      if (!lines_->Next(&line)) return false;
      pending_.clear();
      next_ = 0;
      for (std::string_view field : text::SplitFields(line)) {
        std::size_t start = 0;
        for (std::size_t i = 0; i < field.size(); ++i) {
          if (field[i] != '{' && field[i] != '}') continue;
          if (i > start) Push(field.substr(start, i - start));
          Push(field.substr(i, 1));
          start = i + 1;
        }
        if (start < field.size()) Push(field.substr(start));
      }
    }
    return true;
  }
  void Push(std::string_view text) { pending_.push_back({text, lines_->line_number()}); }

  LineReader* lines_;
  std::vector<Token> pending_;
  std::size_t next_ = 0;
};

// One channel of a joint: a translation or a rotation about one axis.
struct Channel {
  bool rotation = false;
  int axis = 0;  // 0 = x, 1 = y, 2 = z
};

std::optional<Channel> ParseChannelName(std::string_view name) {
  static constexpr std::array<std::string_view, 6> kNames = {"Xposition", "Yposition", "Zposition",
                                                             "Xrotation", "Yrotation", "Zrotation"};
  for (int i = 0; i < 6; ++i) {
    // Case-insensitive: "XRotation" and "xrotation" occur in the wild.
    if (EqualsIgnoreCase(name, kNames[i])) return Channel{i >= 3, i % 3};
  }
  return std::nullopt;
}

// What the reader keeps per segment besides the Skeleton itself, in file
// units and file order.
struct JointInfo {
  Eigen::Vector3d offset_in_file_units = Eigen::Vector3d::Zero();
  std::vector<Channel> channels;  // in CHANNELS order
  int first_value = 0;            // column of channels[0] in a frame row
};

// A JOINT or ROOT whose closing brace has not been read yet.
struct OpenJoint {
  SegmentIndex index;
  int open_line = 0;
  int end_sites = 0;  // End Sites read so far, to name further ones uniquely
};

// A Motion stores every segment in every frame (one RigidTransform, 64
// bytes, per sample), End Sites and joints without channels included. A short
// file with a large hierarchy and one-value frame rows would so make a motion
// a thousand times its size (200,000 rows of "0" under 32 segments: 0.4 MB
// of text, 400 MB of motion). Real files spend 15 to 25 bytes of text per
// sample (CMU 131_01.bvh: 19; rows of integer zeros about 5), so a motion may
// hold at most one sample per kMinBytesPerSample bytes of input, plus
// kFreeSamples so that small files with large skeletons still read. The
// motion then stays within about 32 times the file size (plus 4 MB). The
// ASF/AMC reader applies the same rule.
constexpr long long kMinBytesPerSample = 2;
constexpr long long kFreeSamples = 1 << 16;

// Frame times are written rounded (CMU: ".0083333" for 120 Hz, which inverts
// to 120.0005 Hz); a rate within 0.05% of a whole number is taken to be that
// number so that downstream resampling and time stamps see the intended rate.
double FrameRateFromFrameTime(double frame_time_s) {
  const double rate_hz = 1.0 / frame_time_s;
  const double whole_hz = std::round(rate_hz);
  if (whole_hz >= 1.0 && std::abs(rate_hz - whole_hz) <= 5e-4 * whole_hz) {
    return whole_hz;
  }
  return rate_hz;
}

class BvhParser {
 public:
  BvhParser(std::string_view text, std::string_view file_name, const BvhReadOptions& options)
      : text_(text), lines_(text, std::string(file_name)), tokens_(&lines_), options_(options) {}

  Result<LoadedMotion> Parse() {
    MOCAP_RETURN_IF_ERROR(ParseHierarchy());
    MOCAP_RETURN_IF_ERROR(ParseMotionHeader());
    MOCAP_RETURN_IF_ERROR(ParseFrameRows());
    return Build();
  }

 private:
  Status Error(int line, std::string_view what) const { return lines_.ErrorAt(line, what); }
  Status EndOfFile(std::string_view expected) const {
    return Error(tokens_.line(), "unexpected end of file, expected " + std::string(expected));
  }

  Status ExpectKeyword(std::string_view keyword, std::string_view context, Token* token) {
    if (!tokens_.Next(token)) {
      return EndOfFile(std::string(keyword) + " " + std::string(context));
    }
    if (!EqualsIgnoreCase(token->text, keyword)) {
      return Error(token->line, "expected " + std::string(keyword) + " " + std::string(context) +
                                    ", got " + Quote(token->text));
    }
    return Status::Ok();
  }

  Status ExpectNumber(std::string_view what, double* value) {
    Token token;
    if (!tokens_.Next(&token)) return EndOfFile(what);
    if (!text::ParseDouble(token.text, value)) {
      return Error(token.line, "expected " + std::string(what) + ", got " + Quote(token.text));
    }
    return Status::Ok();
  }

  // "Key: value", "Key:value" (some writers omit the space).
  Status ExpectKeyValue(std::string_view key, std::string_view context, Token* value) {
    Token token;
    if (!tokens_.Next(&token)) return EndOfFile(std::string(context));
    if (EqualsIgnoreCase(token.text, key)) {
      if (!tokens_.Next(value)) {
        return EndOfFile("a value after " + std::string(context));
      }
      return Status::Ok();
    }
    if (token.text.size() > key.size() && EqualsIgnoreCase(token.text.substr(0, key.size()), key)) {
      *value = {token.text.substr(key.size()), token.line};
      return Status::Ok();
    }
    return Error(token.line, "expected " + std::string(context) + ", got " + Quote(token.text));
  }

  Status ParseHierarchy() {
    Token token;
    MOCAP_RETURN_IF_ERROR(ExpectKeyword("HIERARCHY", "at the start of a BVH file", &token));
    while (true) {
      if (!tokens_.Next(&token)) {
        return EndOfFile(skeleton_.size() == 0 ? "ROOT" : "ROOT or MOTION");
      }
      if (EqualsIgnoreCase(token.text, "ROOT")) {
        MOCAP_RETURN_IF_ERROR(ParseJointTree(token));
      } else if (EqualsIgnoreCase(token.text, "MOTION") && skeleton_.size() > 0) {
        return Status::Ok();
      } else {
        return Error(token.line, std::string("expected ") +
                                     (skeleton_.size() == 0 ? "ROOT" : "ROOT or MOTION") +
                                     ", got " + Quote(token.text));
      }
    }
  }

  // A ROOT and everything below it. Iterative with an explicit stack, so
  // that deep nesting in a hostile file cannot overflow the call stack.
  Status ParseJointTree(const Token& root_keyword) {
    std::vector<OpenJoint> open;
    MOCAP_RETURN_IF_ERROR(OpenJointBlock(root_keyword, SegmentIndex(), &open));
    Token token;
    while (!open.empty()) {
      const OpenJoint& current = open.back();
      const std::string& name = skeleton_.segment(current.index).name;
      const std::string closing = "JOINT, End Site or '}' closing " + Quote(name) +
                                  " (opened at line " + std::to_string(current.open_line) + ")";
      if (!tokens_.Next(&token)) return EndOfFile(closing);
      if (EqualsIgnoreCase(token.text, "JOINT")) {
        MOCAP_RETURN_IF_ERROR(OpenJointBlock(token, current.index, &open));
      } else if (EqualsIgnoreCase(token.text, "End")) {
        MOCAP_RETURN_IF_ERROR(ParseEndSite(token, &open.back()));
      } else if (token.text == "}") {
        open.pop_back();
      } else if (ParseChannelName(token.text)) {
        return Error(token.line, "more channel names than CHANNELS declared for " + Quote(name) +
                                     ": " + Quote(token.text));
      } else {
        return Error(token.line, "expected " + closing + ", got " + Quote(token.text));
      }
    }
    return Status::Ok();
  }

  // "<ROOT|JOINT> name { OFFSET x y z [CHANNELS n ...]" (OFFSET and CHANNELS
  // in either order), leaving the block open on `open`.
  Status OpenJointBlock(const Token& keyword, SegmentIndex parent, std::vector<OpenJoint>* open) {
    const std::string kind(keyword.text);
    Token name;
    if (!tokens_.Next(&name)) return EndOfFile("a name after " + kind);
    if (name.text == "{" || name.text == "}") {
      return Error(name.line, "expected a name after " + kind + ", got " + Quote(name.text));
    }
    Token brace;
    if (!tokens_.Next(&brace)) {
      return EndOfFile("'{' after " + kind + " " + Quote(name.text));
    }
    if (brace.text != "{") {
      return Error(brace.line, "expected '{' after " + kind + " " + Quote(name.text) + ", got " +
                                   Quote(brace.text));
    }
    MOCAP_ASSIGN_OR_RETURN(const SegmentIndex index, AddSegment(name, parent, /*end_site=*/false));
    open->push_back({index, keyword.line, 0});

    bool have_offset = false;
    bool have_channels = false;
    Token token;
    while (tokens_.Peek(&token)) {
      if (!have_offset && EqualsIgnoreCase(token.text, "OFFSET")) {
        MOCAP_RETURN_IF_ERROR(ParseOffset(index));
        have_offset = true;
      } else if (!have_channels && EqualsIgnoreCase(token.text, "CHANNELS")) {
        MOCAP_RETURN_IF_ERROR(ParseChannels(index));
        have_channels = true;
      } else {
        break;
      }
    }
    if (!have_offset) {
      const std::string expected = "OFFSET in " + kind + " " + Quote(name.text) +
                                   " (opened at line " + std::to_string(keyword.line) + ")";
      if (!tokens_.Peek(&token)) return EndOfFile(expected);
      return Error(token.line, "expected " + expected + ", got " + Quote(token.text));
    }
    return Status::Ok();
  }

  // "End Site { OFFSET x y z }": a segment without channels, named after its
  // parent ("LeftToe_end"; a second End Site of the same joint "_end2").
  Status ParseEndSite(const Token& end_keyword, OpenJoint* parent) {
    Token token;
    MOCAP_RETURN_IF_ERROR(ExpectKeyword("Site", "after End", &token));
    if (!tokens_.Next(&token)) return EndOfFile("'{' after End Site");
    if (token.text != "{") {
      return Error(token.line, "expected '{' after End Site, got " + Quote(token.text));
    }
    ++parent->end_sites;
    std::string name = skeleton_.segment(parent->index).name + "_end";
    if (parent->end_sites > 1) name += std::to_string(parent->end_sites);
    MOCAP_ASSIGN_OR_RETURN(const SegmentIndex index,
                           AddSegment({name, end_keyword.line}, parent->index, /*end_site=*/true));
    const std::string context =
        "in End Site (opened at line " + std::to_string(end_keyword.line) + ")";
    MOCAP_RETURN_IF_ERROR(ExpectKeyword("OFFSET", context, &token));
    MOCAP_RETURN_IF_ERROR(ReadOffsetValues(index));
    if (!tokens_.Next(&token)) return EndOfFile("'}' closing End Site");
    if (token.text != "}") {
      return Error(token.line, "expected '}' closing End Site (opened at line " +
                                   std::to_string(end_keyword.line) + "), got " +
                                   Quote(token.text));
    }
    return Status::Ok();
  }

  Result<SegmentIndex> AddSegment(const Token& name, SegmentIndex parent, bool end_site) {
    Segment segment;
    segment.name = std::string(name.text);
    segment.parent = parent;
    segment.end_site = end_site;
    Result<SegmentIndex> index = skeleton_.AddSegment(std::move(segment));
    if (!index.ok()) return Error(name.line, index.status().message());
    joints_.emplace_back();
    return index;
  }

  Status ParseOffset(SegmentIndex index) {
    Token keyword;
    tokens_.Next(&keyword);  // OFFSET, already peeked
    return ReadOffsetValues(index);
  }

  Status ReadOffsetValues(SegmentIndex index) {
    Eigen::Vector3d& offset = joints_[index.value()].offset_in_file_units;
    static constexpr std::array<std::string_view, 3> kWhat = {
        "the OFFSET x value", "the OFFSET y value", "the OFFSET z value"};
    for (int i = 0; i < 3; ++i) {
      MOCAP_RETURN_IF_ERROR(ExpectNumber(kWhat[i], &offset[i]));
    }
    return Status::Ok();
  }

  Status ParseChannels(SegmentIndex index) {
    Token keyword;
    tokens_.Next(&keyword);  // CHANNELS, already peeked
    Token count_token;
    if (!tokens_.Next(&count_token)) {
      return EndOfFile("a channel count after CHANNELS");
    }
    long long count = 0;
    if (!text::ParseInt(count_token.text, &count)) {
      return Error(count_token.line,
                   "expected a channel count after CHANNELS, got " + Quote(count_token.text));
    }
    // Six is every translation and rotation axis once; more cannot be
    // meaningful and would let a header number size the frame rows.
    if (count < 0 || count > 6) {
      return Error(count_token.line,
                   "CHANNELS count " + Quote(count_token.text) + " out of range, expected 0 to 6");
    }
    JointInfo& joint = joints_[index.value()];
    joint.first_value = total_channels_;
    bool seen[6] = {false, false, false, false, false, false};
    for (long long i = 0; i < count; ++i) {
      const std::string expected = "channel name " + std::to_string(i + 1) + " of " +
                                   std::to_string(count) + " (CHANNELS at line " +
                                   std::to_string(keyword.line) + ")";
      Token name;
      if (!tokens_.Next(&name)) return EndOfFile(expected);
      const std::optional<Channel> channel = ParseChannelName(name.text);
      if (!channel) {
        return Error(name.line, "expected " + expected + " (Xposition ... Zrotation), got " +
                                    Quote(name.text));
      }
      const int slot = (channel->rotation ? 3 : 0) + channel->axis;
      if (seen[slot]) {
        return Error(name.line,
                     "channel " + Quote(name.text) + " listed twice in one CHANNELS line");
      }
      seen[slot] = true;
      joint.channels.push_back(*channel);
    }
    total_channels_ += static_cast<int>(count);
    return Status::Ok();
  }

  Status ParseMotionHeader() {
    Token value;
    MOCAP_RETURN_IF_ERROR(ExpectKeyValue("Frames:", "'Frames:' after MOTION", &value));
    frames_line_ = value.line;
    if (!text::ParseInt(value.text, &declared_frames_)) {
      return Error(value.line,
                   "expected a whole frame count after Frames:, got " + Quote(value.text));
    }
    if (declared_frames_ < 0) {
      return Error(value.line, "Frames: " + Quote(value.text) + " is negative");
    }
    Token token;
    MOCAP_RETURN_IF_ERROR(ExpectKeyword("Frame", "Time: after Frames:", &token));
    MOCAP_RETURN_IF_ERROR(ExpectKeyValue("Time:", "'Frame Time:'", &value));
    double frame_time_s = 0.0;
    if (!text::ParseDouble(value.text, &frame_time_s)) {
      return Error(value.line, "expected the frame time in seconds after Frame Time:, got " +
                                   Quote(value.text));
    }
    if (!(frame_time_s > 0.0) || !std::isfinite(1.0 / frame_time_s)) {
      return Error(value.line,
                   "Frame Time: " + Quote(value.text) + " is not a positive time in seconds");
    }
    frame_rate_hz_ = FrameRateFromFrameTime(frame_time_s);
    if (tokens_.LineHasMore(&token)) {
      return Error(token.line,
                   "expected the end of the Frame Time: line, got " + Quote(token.text));
    }
    if (total_channels_ == 0 && declared_frames_ > 0) {
      // Rows of zero values are blank lines, which are skipped; counting them
      // instead would let the header number alone size the motion.
      return Error(frames_line_, "Frames: " + std::to_string(declared_frames_) +
                                     " but the hierarchy declares no channels");
    }
    return CheckDeclaredFramesFit();
  }

  // Refuses a Frames: count the file cannot hold before anything is sized
  // from it, and a motion out of proportion to the file (kMinBytesPerSample).
  Status CheckDeclaredFramesFit() const {
    const long long file_bytes = static_cast<long long>(text_.size());
    // A row is total_channels_ values of at least one character, each
    // followed by a separator (the last row may lack its newline). The
    // whole file is a loose bound on the rows' share of it.
    const long long row_bytes = 2LL * std::max(total_channels_, 1);
    const long long most_rows = (file_bytes + 1) / row_bytes;
    if (declared_frames_ > most_rows) {
      return Error(frames_line_, "truncated file: Frames: " + std::to_string(declared_frames_) +
                                     " declared here, but this " + std::to_string(file_bytes) +
                                     "-byte file can hold at most " + std::to_string(most_rows) +
                                     " frame rows of " + std::to_string(total_channels_) +
                                     " values");
    }
    const long long segments = skeleton_.size();
    const long long most_samples = kFreeSamples + file_bytes / kMinBytesPerSample;
    if (declared_frames_ > most_samples / segments) {
      return Error(frames_line_,
                   "Frames: " + std::to_string(declared_frames_) + " of " +
                       std::to_string(segments) + " segments each (" +
                       std::to_string(total_channels_) +
                       (total_channels_ == 1 ? " channel" : " channels") +
                       " per row) is more motion than this " + std::to_string(file_bytes) +
                       "-byte file can describe: at most " + std::to_string(most_samples) +
                       " frames x segments (one per " + std::to_string(kMinBytesPerSample) +
                       " bytes of input, plus " + std::to_string(kFreeSamples) +
                       "); refused so that memory stays in proportion to the file");
    }
    return Status::Ok();
  }

  // One line per frame with exactly total_channels_ numbers; blank lines
  // (trailing ones are common) are skipped.
  Status ParseFrameRows() {
    // CheckDeclaredFramesFit bounds Frames: by the file size, so this
    // reservation is at most four times the file (8-byte doubles, values
    // of two bytes or more).
    values_.reserve(static_cast<std::size_t>(declared_frames_) *
                    static_cast<std::size_t>(total_channels_));
    std::string_view last_value;
    int last_row_line = 0;
    std::string_view line;
    while (lines_.Next(&line)) {
      const std::vector<std::string_view> fields = text::SplitFields(line);
      if (fields.empty()) continue;
      if (num_rows_ >= declared_frames_ || num_rows_ >= std::numeric_limits<int>::max()) {
        return lines_.Error("more frame rows than Frames: " + std::to_string(declared_frames_) +
                            " (line " + std::to_string(frames_line_) + ")");
      }
      if (static_cast<long long>(fields.size()) != total_channels_) {
        return lines_.Error("expected " + std::to_string(total_channels_) + " values in frame " +
                            std::to_string(num_rows_) + " (one per channel), got " +
                            std::to_string(fields.size()));
      }
      for (std::size_t i = 0; i < fields.size(); ++i) {
        double value = 0.0;
        if (!text::ParseDouble(fields[i], &value)) {
          return lines_.Error("expected a number as value " + std::to_string(i + 1) + " of frame " +
                              std::to_string(num_rows_) + ", got " + Quote(fields[i]));
        }
        values_.push_back(value);
      }
      last_value = fields.back();
      last_row_line = lines_.line_number();
      ++num_rows_;
    }
    // A file cut inside the last row's last number still parses, as a
    // shorter number ("-16.7771" read as "-16.77"). Files without a final
    // newline are legitimate, so this is a warning, not an error; a last
    // value followed by a space or tab was written whole and is not warned
    // about.
    if (!last_value.empty() &&
        last_value.data() + last_value.size() == text_.data() + text_.size()) {
      warnings_.push_back(lines_.file_name() + ":" + std::to_string(last_row_line) +
                          ": the file ends without a newline inside the motion data; its "
                          "last value may be cut (read as " +
                          Quote(last_value) + ")");
    }
    if (num_rows_ < declared_frames_) {
      return Error(frames_line_, "truncated file: Frames: " + std::to_string(declared_frames_) +
                                     " declared here, but only " + std::to_string(num_rows_) +
                                     " frame rows follow");
    }
    return Status::Ok();
  }

  // Highest minus lowest base-pose joint position along Y (BVH is Y-up), in
  // file units, over every segment including End Sites.
  double BasePoseHeight() const {
    std::vector<Eigen::Vector3d> position(joints_.size());
    double low = std::numeric_limits<double>::infinity();
    double high = -low;
    for (int s = 0; s < skeleton_.size(); ++s) {
      const SegmentIndex parent = skeleton_.segments()[s].parent;
      position[s] = joints_[s].offset_in_file_units;
      if (parent.valid()) position[s] += position[parent.value()];
      low = std::min(low, position[s].y());
      high = std::max(high, position[s].y());
    }
    return high - low;
  }

  // The length unit: the option's, else guessed from the base-pose height
  // (with a warning saying so), else centimetres. Sets loaded.length_unit.
  LengthUnit ChooseLengthUnit(LoadedMotion& loaded) const {
    LengthUnit unit = LengthUnit::kCentimetre;
    if (options_.length_unit) {
      unit = *options_.length_unit;
      loaded.length_unit = std::string(LengthUnitName(unit));
      return unit;
    }
    const double height = BasePoseHeight();
    char height_text[32];
    std::snprintf(height_text, sizeof(height_text), "%.4g", height);
    const std::optional<LengthUnit> guess = GuessLengthUnitFromHeight(height);
    if (guess) {
      unit = *guess;
      loaded.length_unit =
          std::string(LengthUnitName(unit)) + " (guessed from height " + height_text + ")";
      loaded.warnings.push_back(
          "BVH files do not state their length unit; guessed '" +
          std::string(LengthUnitName(unit)) + "' from the base-pose height " + height_text +
          " (file units, along Y); override with --bvh-unit (BvhReadOptions::length_unit)");
    } else {
      loaded.length_unit = std::string(LengthUnitName(unit)) + " (default; height " + height_text +
                           " fits no known unit)";
      loaded.warnings.push_back(
          "BVH files do not state their length unit and the base-pose "
          "height " +
          std::string(height_text) +
          " (file units, along Y) fits none of m, cm, mm or CMU units; "
          "assumed 'cm'; override with --bvh-unit (BvhReadOptions::length_unit)");
    }
    return unit;
  }

  // parent_from_segment of a joint with channels in one frame `row`.
  // Position channels add to OFFSET: translation = OFFSET + positions.
  // Roots (CMU and most writers) have OFFSET 0 and absolute positions,
  // where this agrees with reading positions as replacing OFFSET; for
  // six-channel children it is the common "offset, then channel
  // translation" reading. The translation does not depend on where
  // position channels stand among the rotation channels; rotations
  // compose in CHANNELS order, so "Zrotation Xrotation Yrotation" is
  // Rz * Rx * Ry (applied to a vector, Y acts first).
  static RigidTransform JointPose(const JointInfo& joint, const double* row,
                                  double metres_per_unit) {
    Eigen::Vector3d translation = joint.offset_in_file_units;
    Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
    for (std::size_t c = 0; c < joint.channels.size(); ++c) {
      const Channel& channel = joint.channels[c];
      const double value = row[joint.first_value + c];
      if (channel.rotation) {
        rotation =
            rotation * Eigen::AngleAxisd(DegToRad(value), Eigen::Vector3d::Unit(channel.axis));
      } else {
        translation[channel.axis] += value;
      }
    }
    return RigidTransform(rotation, translation * metres_per_unit);
  }

  Result<LoadedMotion> Build() {
    LoadedMotion loaded;
    loaded.format = MotionFormat::kBvh;
    loaded.angle_unit = "degrees";
    loaded.warnings = std::move(warnings_);
    const double metres_per_unit = MetresPerUnit(ChooseLengthUnit(loaded));

    for (int s = 0; s < skeleton_.size(); ++s) {
      skeleton_.mutable_segment(SegmentIndex(s)).parent_from_segment_base =
          RigidTransform::FromTranslation(joints_[s].offset_in_file_units * metres_per_unit);
    }

    Motion motion(std::move(skeleton_), static_cast<int>(num_rows_), frame_rate_hz_);
    motion.set_up_axis(Axis::kY);
    for (long long f = 0; f < num_rows_; ++f) {
      const double* row = values_.data() + static_cast<std::size_t>(f) * total_channels_;
      for (int s = 0; s < motion.num_segments(); ++s) {
        const JointInfo& joint = joints_[s];
        // Joints without channels (and End Sites) keep the base pose the
        // Motion constructor filled in.
        if (joint.channels.empty()) continue;
        motion.set_parent_from_segment(FrameIndex(static_cast<int>(f)), SegmentIndex(s),
                                       JointPose(joint, row, metres_per_unit));
      }
    }
    loaded.motion = std::move(motion);
    return loaded;
  }

  std::string_view text_;
  LineReader lines_;
  Tokenizer tokens_;
  const BvhReadOptions& options_;

  Skeleton skeleton_;
  std::vector<JointInfo> joints_;  // parallel to skeleton_ segments
  int total_channels_ = 0;

  int frames_line_ = 0;
  long long declared_frames_ = 0;
  double frame_rate_hz_ = 0.0;
  std::vector<double> values_;  // frame-major, total_channels_ per frame
  long long num_rows_ = 0;
  std::vector<std::string> warnings_;  // file:line ones, before Build's
};

}  // namespace

std::optional<LengthUnit> GuessLengthUnitFromHeight(double height_in_file_units) {
  // Human standing heights are about 1.0 to 2.5 m. The ranges are kept
  // disjoint; CMU units (0.056444 m) put a person at 18 to 44, and the CMU
  // BVH conversions measure about 30. Between 50 and 53 both CMU and cm fit;
  // cm wins since 50 to 53 CMU units is a giant of nearly 3 m.
  const double h = height_in_file_units;
  if (h >= 0.5 && h <= 3.0) return LengthUnit::kMetre;
  if (h >= 9.0 && h < 50.0) return LengthUnit::kCmuAsf;
  if (h >= 50.0 && h <= 300.0) return LengthUnit::kCentimetre;
  if (h >= 500.0 && h <= 3000.0) return LengthUnit::kMillimetre;
  return std::nullopt;
}

Result<LoadedMotion> ParseBvh(std::string_view text, std::string_view file_name,
                              const BvhReadOptions& options) {
  return BvhParser(text, file_name, options).Parse();
}

Result<LoadedMotion> ReadBvh(const std::filesystem::path& path, const BvhReadOptions& options) {
  MOCAP_ASSIGN_OR_RETURN(const std::string text, text::ReadFileBytes(path));
  return ParseBvh(text, path.string(), options);
}

}  // namespace mocap
