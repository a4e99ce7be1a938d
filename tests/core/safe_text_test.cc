// The text-safety and JSON policies: control bytes escaped, bytes that are
// not UTF-8 made visible, JSON always valid (nlohmann::json::dump threw on
// such strings, which aborted `mocap info --json` on a Latin-1 file name).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "mocap/core/json_text.h"
#include "mocap/core/safe_text.h"

namespace mocap {
namespace {

TEST(SafeText, EscapesControlBytesButKeepsTheListedOnes) {
  EXPECT_EQ(EscapeControlBytes("cam\x1b[2J\a0"), "cam\\x1b[2J\\x070");
  EXPECT_EQ(EscapeControlBytes("a\nb\tc\x7f"), "a\\x0ab\\x09c\\x7f");
  EXPECT_EQ(EscapeControlBytes("a\nb\tc", "\n\t"), "a\nb\tc");
  EXPECT_EQ(EscapeControlBytes("caf\xc3\xa9"), "caf\xc3\xa9");  // UTF-8 left alone
}

TEST(SafeText, Utf8Validity) {
  EXPECT_TRUE(IsValidUtf8(""));
  EXPECT_TRUE(IsValidUtf8("plain"));
  EXPECT_TRUE(IsValidUtf8("caf\xc3\xa9 \xe2\x82\xac \xf0\x9f\x98\x80"));
  EXPECT_FALSE(IsValidUtf8("w\xe9.c3d"));          // Latin-1
  EXPECT_FALSE(IsValidUtf8("\xc0\xaf"));           // overlong
  EXPECT_FALSE(IsValidUtf8("\xed\xa0\x80"));       // surrogate
  EXPECT_FALSE(IsValidUtf8("\xf4\x90\x80\x80"));   // past U+10FFFF
  EXPECT_FALSE(IsValidUtf8("\xe2\x82"));           // cut sequence
  EXPECT_FALSE(IsValidUtf8("\xff\x1a"));
}

TEST(SafeText, InvalidBytesBecomeVisibleEscapes) {
  int replaced = 0;
  EXPECT_EQ(ToValidUtf8("w\xe9.c3d", &replaced), "w\\xe9.c3d");
  EXPECT_EQ(replaced, 1);
  EXPECT_EQ(ToValidUtf8("\xe2\x82", &replaced), "\\xe2\\x82");
  EXPECT_EQ(replaced, 3);
  EXPECT_EQ(ToValidUtf8("caf\xc3\xa9"), "caf\xc3\xa9");
  // Distinct inputs stay distinct.
  EXPECT_NE(ToValidUtf8("\xe9"), ToValidUtf8("\xe8"));
}

TEST(JsonText, StringsThatAreNotUtf8AreRepairedAndCounted) {
  nlohmann::json document;
  document["file"] = "w\xe9.c3d";
  document["markers"] = {"LASI", "M\xe9t"};
  document["by_name"]["J\xf6int"] = 3;
  document["ok"] = "caf\xc3\xa9";
  // The library itself refuses this document.
  EXPECT_THROW((void)document.dump(), nlohmann::json::type_error);
  const JsonText json = DumpJson(document);
  EXPECT_EQ(json.repaired_strings, 3);
  const nlohmann::json back = nlohmann::json::parse(json.text);
  EXPECT_EQ(back["file"], "w\\xe9.c3d");
  EXPECT_EQ(back["markers"][1], "M\\xe9t");
  EXPECT_EQ(back["by_name"]["J\\xf6int"], 3);
  EXPECT_EQ(back["ok"], "caf\xc3\xa9");
  EXPECT_NE(RepairedStringsNote(json.repaired_strings).find("3 strings"), std::string::npos);
  EXPECT_EQ(RepairedStringsNote(0), "");
}

TEST(JsonText, ValidDocumentsAreWrittenAsTheLibraryWritesThem) {
  const nlohmann::json document = {{"a", 1.5}, {"b", {1, 2, 3}}, {"c", "text\x1b"}, {"d", nullptr}};
  const JsonText json = DumpJson(document);
  EXPECT_EQ(json.repaired_strings, 0);
  EXPECT_EQ(json.text, document.dump(2) + "\n");
  EXPECT_EQ(nlohmann::json::parse(json.text), document);
}

}  // namespace
}  // namespace mocap
