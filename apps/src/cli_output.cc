#include "cli_output.h"

#include <unistd.h>

#include <cstdarg>
#include <cstdio>
#include <iostream>
#include <streambuf>

#include "mocap/core/json_text.h"
#include "mocap/core/safe_text.h"

namespace mocap::apps {
namespace {

// Forwards to another buffer, escaping control bytes on the way.
class ControlEscapingBuffer : public std::streambuf {
 public:
  explicit ControlEscapingBuffer(std::streambuf* target) : target_(target) {}

 protected:
  int_type overflow(int_type ch) override {
    if (traits_type::eq_int_type(ch, traits_type::eof())) return traits_type::not_eof(ch);
    const char c = traits_type::to_char_type(ch);
    const auto byte = static_cast<unsigned char>(c);
    if ((byte < 0x20 || byte == 0x7f) && c != '\n' && c != '\t' && c != '\r') {
      const std::string escaped = EscapeControlBytes(std::string_view(&c, 1));
      return target_->sputn(escaped.data(), static_cast<std::streamsize>(escaped.size())) ==
                     static_cast<std::streamsize>(escaped.size())
                 ? ch
                 : traits_type::eof();
    }
    return target_->sputc(c);
  }
  std::streamsize xsputn(const char* s, std::streamsize n) override {
    std::streamsize done = 0;
    for (; done < n; ++done) {
      if (traits_type::eq_int_type(overflow(traits_type::to_int_type(s[done])), traits_type::eof()))
        break;
    }
    return done;
  }
  int sync() override { return target_->pubsync(); }

 private:
  std::streambuf* target_;
};

void NoteRepaired(int repaired, std::string_view command) {
  if (repaired > 0) std::cerr << command << ": note: " << RepairedStringsNote(repaired) << "\n";
}

}  // namespace

void InstallSafeTerminalStreams() {
  // Static: the streams use them until exit.
  static ControlEscapingBuffer err(std::cerr.rdbuf());
  std::cerr.rdbuf(&err);
  // stdout is data when it goes to a file or pipe (CSV, JSON): left alone.
  if (isatty(STDOUT_FILENO) != 0) {
    static ControlEscapingBuffer out(std::cout.rdbuf());
    std::cout.rdbuf(&out);
  }
}

void PrintOut(const char* format, ...) {
  va_list args;
  va_start(args, format);
  va_list copy;
  va_copy(copy, args);
  const int size = std::vsnprintf(nullptr, 0, format, copy);
  va_end(copy);
  if (size > 0) {
    std::string text(static_cast<std::size_t>(size) + 1, '\0');
    std::vsnprintf(text.data(), text.size(), format, args);
    text.resize(static_cast<std::size_t>(size));
    std::cout << text;
  }
  va_end(args);
}

std::string SafeName(std::string_view name) { return EscapeControlBytes(name); }

void PrintJson(const nlohmann::json& document, std::string_view command) {
  const JsonText json = DumpJson(document);
  std::cout << json.text << std::flush;
  NoteRepaired(json.repaired_strings, command);
}

std::string JsonFileText(const nlohmann::json& document, std::string_view command) {
  JsonText json = DumpJson(document);
  NoteRepaired(json.repaired_strings, command);
  return std::move(json.text);
}

int Fail(std::string_view command, const Status& status) {
  std::cerr << command << ": error: " << status.ToString() << "\n";
  return kExitError;
}

}  // namespace mocap::apps
