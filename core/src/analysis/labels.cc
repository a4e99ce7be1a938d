#include "mocap/core/analysis/labels.h"

#include <algorithm>
#include <cctype>

#include "mocap/core/text.h"

namespace mocap::analysis {

using text::LineReader;

Result<std::vector<LabelInterval>> ReadFrameLabels(const std::filesystem::path& labels_path,
                                                   const std::filesystem::path& names_path,
                                                   int frames_per_label, int num_frames) {
  if (frames_per_label < 1) return InvalidArgumentError("frames per label must be >= 1");
  MOCAP_ASSIGN_OR_RETURN(std::string names_text, text::ReadFileBytes(names_path));
  std::vector<std::string> names;
  {
    LineReader reader(names_text, names_path.string());
    std::string_view line;
    while (reader.Next(&line)) names.emplace_back(text::Trim(line));
    while (!names.empty() && names.back().empty()) names.pop_back();
  }
  MOCAP_ASSIGN_OR_RETURN(std::string text, text::ReadFileBytes(labels_path));
  std::vector<LabelInterval> out;
  LineReader reader(text, labels_path.string());
  std::string_view line;
  long long index = 0;
  const long long expected =
      (static_cast<long long>(num_frames) + frames_per_label - 1) / frames_per_label;
  while (reader.Next(&line)) {
    for (std::string_view field : text::SplitFields(line)) {
      long long k = 0;
      if (!text::ParseInt(field, &k)) {
        return reader.Error("expected a label number, got " + text::Quote(field));
      }
      if (k < 1 || k > static_cast<long long>(names.size()) || names[k - 1].empty()) {
        return reader.Error("label " + std::to_string(k) + " has no name in " +
                            names_path.string() + " (" + std::to_string(names.size()) + " names)");
      }
      if (index >= expected) {
        return reader.Error("more labels than the motion has frames: " + std::to_string(expected) +
                            " labels of " + std::to_string(frames_per_label) + " frames cover " +
                            std::to_string(num_frames) + " frames");
      }
      const int begin = static_cast<int>(index * frames_per_label);
      const int end = std::min(num_frames, begin + frames_per_label);
      const std::string& name = names[k - 1];
      if (!out.empty() && out.back().name == name && out.back().frames.end == begin) {
        out.back().frames.end = end;
      } else {
        out.push_back({{begin, end}, name});
      }
      ++index;
    }
  }
  if (index != expected) {
    return ParseError(labels_path.string(), 0,
                      std::to_string(index) + " labels of " + std::to_string(frames_per_label) +
                          " frames do not cover the motion's " + std::to_string(num_frames) +
                          " frames (expected " + std::to_string(expected) + ")");
  }
  return out;
}

Result<std::vector<LabelInterval>> ReadLabelCsv(const std::filesystem::path& path, int num_frames) {
  MOCAP_ASSIGN_OR_RETURN(std::string text, text::ReadFileBytes(path));
  return ParseLabelCsv(text, path.string(), num_frames);
}

Result<std::vector<LabelInterval>> ParseLabelCsv(std::string_view text, std::string_view file_name,
                                                 int num_frames) {
  // Spreadsheets write a UTF-8 byte-order mark first.
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  LineReader reader(text, std::string(file_name));
  std::vector<LabelInterval> out;
  std::string_view line;
  while (reader.Next(&line)) {
    const std::string_view trimmed = text::Trim(line);
    if (trimmed.empty()) continue;
    if (reader.line_number() == 1 && std::isalpha(static_cast<unsigned char>(trimmed.front()))) {
      continue;  // header
    }
    std::vector<std::string_view> cells;
    std::size_t start = 0;
    for (std::size_t i = 0; i <= trimmed.size(); ++i) {
      if (i == trimmed.size() || trimmed[i] == ',') {
        cells.push_back(text::Trim(trimmed.substr(start, i - start)));
        start = i + 1;
      }
    }
    if (cells.size() != 3) {
      return reader.Error("expected start_frame,end_frame,name, got " +
                          std::to_string(cells.size()) + " cells");
    }
    long long first = 0;
    long long last = 0;
    if (!text::ParseInt(cells[0], &first) || !text::ParseInt(cells[1], &last)) {
      return reader.Error("start_frame and end_frame must be integers");
    }
    if (first < 0 || last < first || last >= num_frames) {
      return reader.Error("interval " + std::to_string(first) + ".." + std::to_string(last) +
                          " is not inside the motion's frames 0.." +
                          std::to_string(num_frames - 1));
    }
    if (cells[2].empty()) return reader.Error("empty label name");
    if (!out.empty() && first < out.back().frames.end) {
      return reader.Error("interval overlaps or precedes the previous one");
    }
    out.push_back({{static_cast<int>(first), static_cast<int>(last) + 1}, std::string(cells[2])});
  }
  if (out.empty()) return ParseError(file_name, 0, "no label rows");
  return out;
}

std::vector<std::string> LabelPerFrame(const std::vector<LabelInterval>& labels, int num_frames) {
  std::vector<std::string> out(static_cast<std::size_t>(std::max(0, num_frames)));
  for (const LabelInterval& l : labels) {
    for (int f = std::max(0, l.frames.begin); f < std::min(num_frames, l.frames.end); ++f) {
      out[f] = l.name;
    }
  }
  return out;
}

}  // namespace mocap::analysis
