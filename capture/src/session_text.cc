// session.txt: the take's metadata as "key = value" lines.
#include <limits>
#include <map>
#include <set>
#include <utility>

#include "mocap/capture/recording.h"
#include "mocap/core/text.h"
#include "recording_internal.h"

namespace mocap::capture {
namespace {

using namespace recording_internal;
using text::Quote;
using text::Trim;

constexpr std::string_view kSessionFormat = "mocap-capture-session";
constexpr int kSessionVersion = 1;
// rig.yaml and masks, which capture stores without reading.
constexpr std::int64_t kMaxOpaqueFileBytes = std::int64_t{256} << 20;

struct KeyValue {
  std::string value;
  int line = 0;
  bool used = false;
};

class SessionKeys {
 public:
  SessionKeys(std::map<std::string, KeyValue> keys, std::string_view file)
      : keys_(std::move(keys)), file_(file) {}

  Result<const KeyValue*> Get(const std::string& key) {
    auto it = keys_.find(key);
    if (it == keys_.end()) return ParseError(file_, 0, "missing key '" + key + "'");
    it->second.used = true;
    return &it->second;
  }
  bool Has(const std::string& key) const { return keys_.count(key) > 0; }
  Status Error(const KeyValue& kv, const std::string& key, std::string_view what) const {
    return ParseError(file_, kv.line, key + ": " + std::string(what));
  }
  Result<std::int64_t> Int(const std::string& key, std::int64_t min, std::int64_t max) {
    MOCAP_ASSIGN_OR_RETURN(const KeyValue* kv, Get(key));
    std::int64_t v = 0;
    if (!ParseI64(kv->value, &v) || v < min || v > max) {
      return Error(*kv, key,
                   "expected an integer in [" + std::to_string(min) + ", " + std::to_string(max) +
                       "], got " + Quote(kv->value));
    }
    return v;
  }
  Status CheckAllUsed() const {
    for (const auto& [key, kv] : keys_) {
      if (!kv.used) return ParseError(file_, kv.line, "unknown key " + Quote(key));
    }
    return Status::Ok();
  }

 private:
  std::map<std::string, KeyValue> keys_;
  std::string file_;
};

void AppendLine(std::string& out, std::string_view key, std::string_view value) {
  out.append(key).append(" = ").append(value).append("\n");
}
void AppendIntLine(std::string& out, std::string_view key, std::int64_t value) {
  out.append(key).append(" = ");
  AppendI64(out, value);
  out += "\n";
}

constexpr std::int64_t kI64Max = std::numeric_limits<std::int64_t>::max();
constexpr std::int64_t kI64Min = std::numeric_limits<std::int64_t>::min();

// The "key = value" lines by key; blank and '#' lines skipped.
Result<std::map<std::string, KeyValue>> ReadKeyValues(std::string_view text,
                                                      std::string_view file_name) {
  std::map<std::string, KeyValue> keys;
  int line_number = 0;
  for (std::size_t pos = 0; pos < text.size();) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view line = Trim(text.substr(pos, end - pos));
    pos = end + 1;
    ++line_number;
    if (line.empty() || line.front() == '#') continue;
    const std::size_t eq = line.find('=');
    if (eq == std::string_view::npos) {
      return ParseError(file_name, line_number, "expected 'key = value', got " + Quote(line));
    }
    const std::string key(Trim(line.substr(0, eq)));
    auto [it, inserted] =
        keys.emplace(key, KeyValue{std::string(Trim(line.substr(eq + 1))), line_number, false});
    if (!inserted) {
      return ParseError(file_name, line_number,
                        "key " + Quote(key) + " repeats line " + std::to_string(it->second.line));
    }
  }
  return keys;
}

// format, version, nominal_rate_hz, sync, start_host_ns and rig_bytes.
Status ParseSessionHeader(SessionKeys& k, std::string_view file_name, SessionText* out) {
  SessionInfo& s = out->session;
  MOCAP_ASSIGN_OR_RETURN(const KeyValue* format, k.Get("format"));
  if (format->value != kSessionFormat) {
    return k.Error(*format, "format",
                   "expected " + std::string(kSessionFormat) + ", got " + Quote(format->value));
  }
  MOCAP_ASSIGN_OR_RETURN(const KeyValue* version, k.Get("version"));
  if (version->value != std::to_string(kSessionVersion)) {
    return UnsupportedError(std::string(file_name) + ":" + std::to_string(version->line) +
                            ": session format version " + Quote(version->value) +
                            " (this build reads " + std::to_string(kSessionVersion) + ")");
  }
  MOCAP_ASSIGN_OR_RETURN(const KeyValue* rate, k.Get("nominal_rate_hz"));
  if (!text::ParseDouble(rate->value, &s.nominal_rate_hz) || s.nominal_rate_hz <= 0.0) {
    return k.Error(*rate, "nominal_rate_hz", "expected a positive rate, got " + Quote(rate->value));
  }
  MOCAP_ASSIGN_OR_RETURN(const KeyValue* sync, k.Get("sync"));
  if (sync->value == "hardware") {
    s.sync = SyncMode::kHardwareTrigger;
  } else if (sync->value == "free") {
    s.sync = SyncMode::kFreeRunning;
  } else {
    return k.Error(*sync, "sync", "expected hardware or free, got " + Quote(sync->value));
  }
  MOCAP_ASSIGN_OR_RETURN(const std::int64_t start_ns, k.Int("start_host_ns", kI64Min, kI64Max));
  s.start = HostFromNs(start_ns);
  MOCAP_ASSIGN_OR_RETURN(out->rig_bytes, k.Int("rig_bytes", 0, kMaxOpaqueFileBytes));
  return Status::Ok();
}

// The camera.<i>.* keys; `ids` collects the ids seen so far, to refuse repeats.
Status ParseSessionCamera(SessionKeys& k, std::size_t i, std::set<std::string>& ids,
                          RecordedCamera* camera, std::optional<std::int64_t>* mask_bytes) {
  const std::string prefix = "camera." + std::to_string(i) + ".";
  MOCAP_ASSIGN_OR_RETURN(const KeyValue* id, k.Get(prefix + "id"));
  if (!CameraIdUsable(id->value) || !ids.insert(id->value).second) {
    return k.Error(*id, prefix + "id", "unusable or repeated camera id " + Quote(id->value));
  }
  camera->id = CameraId(id->value);
  MOCAP_ASSIGN_OR_RETURN(const std::int64_t width, k.Int(prefix + "width_px", 1, 65536));
  MOCAP_ASSIGN_OR_RETURN(const std::int64_t height, k.Int(prefix + "height_px", 1, 65536));
  MOCAP_ASSIGN_OR_RETURN(const std::int64_t stride, k.Int(prefix + "stride_bytes", 1, 1 << 20));
  camera->format.width_px = static_cast<int>(width);
  camera->format.height_px = static_cast<int>(height);
  camera->format.stride_bytes = static_cast<int>(stride);
  MOCAP_ASSIGN_OR_RETURN(const KeyValue* pixel, k.Get(prefix + "pixel_format"));
  Result<PixelFormat> pixel_format = ParsePixelFormat(pixel->value);
  if (!pixel_format.ok()) {
    return k.Error(*pixel, prefix + "pixel_format", pixel_format.status().message());
  }
  camera->format.pixel_format = *pixel_format;
  const Status valid = ValidateFrameFormat(camera->format);
  if (!valid.ok()) return k.Error(*pixel, prefix + "pixel_format", valid.message());
  if (k.Has(prefix + "mask_bytes")) {
    MOCAP_ASSIGN_OR_RETURN(*mask_bytes, k.Int(prefix + "mask_bytes", 0, kMaxOpaqueFileBytes));
  }
  return Status::Ok();
}

// complete and frame_sets, the lines Close rewrites.
Status ParseSessionCompletion(SessionKeys& k, SessionText* out) {
  MOCAP_ASSIGN_OR_RETURN(const KeyValue* complete, k.Get("complete"));
  if (complete->value != "true" && complete->value != "false") {
    return k.Error(*complete, "complete", "expected true or false, got " + Quote(complete->value));
  }
  out->complete = complete->value == "true";
  if (k.Has("frame_sets")) {
    MOCAP_ASSIGN_OR_RETURN(out->frame_sets, k.Int("frame_sets", 0, kI64Max));
  }
  return Status::Ok();
}

}  // namespace

namespace recording_internal {

std::string SessionTextBody(const SessionInfo& session) {
  std::string out = "# mocap capture session (see mocap/capture/recording.h)\n";
  AppendLine(out, "format", kSessionFormat);
  AppendIntLine(out, "version", kSessionVersion);
  out += "nominal_rate_hz = ";
  AppendShortest(out, session.nominal_rate_hz);
  out += "\n";
  AppendLine(out, "sync", SyncModeName(session.sync));
  AppendIntLine(out, "start_host_ns", HostNs(session.start));
  AppendIntLine(out, "rig_bytes", static_cast<std::int64_t>(session.rig_snapshot.size()));
  AppendIntLine(out, "cameras", static_cast<std::int64_t>(session.cameras.size()));
  for (std::size_t i = 0; i < session.cameras.size(); ++i) {
    const RecordedCamera& camera = session.cameras[i];
    const std::string prefix = "camera." + std::to_string(i) + ".";
    AppendLine(out, prefix + "id", camera.id.str());
    AppendIntLine(out, prefix + "width_px", camera.format.width_px);
    AppendIntLine(out, prefix + "height_px", camera.format.height_px);
    AppendLine(out, prefix + "pixel_format", PixelFormatName(camera.format.pixel_format));
    AppendIntLine(out, prefix + "stride_bytes", camera.format.stride_bytes);
    if (camera.static_mask) {
      AppendIntLine(out, prefix + "mask_bytes",
                    static_cast<std::int64_t>(camera.static_mask->size()));
    }
  }
  return out;
}

std::string SessionTextCompletion(bool complete, std::optional<std::int64_t> frame_sets) {
  std::string out;
  AppendLine(out, "complete", complete ? "true" : "false");
  if (frame_sets) AppendIntLine(out, "frame_sets", *frame_sets);
  return out;
}

}  // namespace recording_internal

std::string FormatSessionText(const SessionInfo& session, bool complete,
                              std::optional<std::int64_t> frame_sets) {
  return SessionTextBody(session) + SessionTextCompletion(complete, frame_sets);
}

Result<SessionText> ParseSessionText(std::string_view text, std::string_view file_name) {
  using KeyValues = std::map<std::string, KeyValue>;
  MOCAP_ASSIGN_OR_RETURN(KeyValues keys, ReadKeyValues(text, file_name));
  SessionKeys k(std::move(keys), file_name);
  SessionText out;
  MOCAP_RETURN_IF_ERROR(ParseSessionHeader(k, file_name, &out));
  MOCAP_ASSIGN_OR_RETURN(const std::int64_t cameras, k.Int("cameras", 1, kMaxCameras));
  out.session.cameras.resize(static_cast<std::size_t>(cameras));
  out.mask_bytes.resize(static_cast<std::size_t>(cameras));
  std::set<std::string> ids;
  for (std::size_t i = 0; i < out.session.cameras.size(); ++i) {
    MOCAP_RETURN_IF_ERROR(
        ParseSessionCamera(k, i, ids, &out.session.cameras[i], &out.mask_bytes[i]));
  }
  MOCAP_RETURN_IF_ERROR(ParseSessionCompletion(k, &out));
  MOCAP_RETURN_IF_ERROR(k.CheckAllUsed());
  return out;
}

}  // namespace mocap::capture
