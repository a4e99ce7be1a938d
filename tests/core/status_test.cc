#include "mocap/core/status.h"

#include <gtest/gtest.h>

#include <memory>
#include <sstream>
#include <string>
#include <vector>

namespace mocap {
namespace {

TEST(StatusTest, DefaultIsOk) {
  const Status status;
  EXPECT_TRUE(status.ok());
  EXPECT_EQ(status.code(), ErrorCode::kOk);
  EXPECT_EQ(status.message(), "");
  EXPECT_EQ(status.ToString(), "OK");
  EXPECT_TRUE(Status::Ok().ok());
}

TEST(StatusTest, ErrorCarriesCodeAndMessage) {
  const Status status(ErrorCode::kTimeout, "camera 2 did not answer");
  EXPECT_FALSE(status.ok());
  EXPECT_EQ(status.code(), ErrorCode::kTimeout);
  EXPECT_EQ(status.message(), "camera 2 did not answer");
  EXPECT_EQ(status.ToString(), "Timeout: camera 2 did not answer");
}

TEST(StatusTest, HelpersSetTheirCode) {
  struct Case {
    Status status;
    ErrorCode code;
    std::string_view name;
  };
  const std::vector<Case> cases = {
      {InvalidArgumentError("m"), ErrorCode::kInvalidArgument, "InvalidArgument"},
      {NotFoundError("m"), ErrorCode::kNotFound, "NotFound"},
      {IoError("m"), ErrorCode::kIoError, "IoError"},
      {FailedPreconditionError("m"), ErrorCode::kFailedPrecondition, "FailedPrecondition"},
      {UnsupportedError("m"), ErrorCode::kUnsupported, "Unsupported"},
      {InternalError("m"), ErrorCode::kInternal, "Internal"},
  };
  for (const Case& c : cases) {
    EXPECT_FALSE(c.status.ok());
    EXPECT_EQ(c.status.code(), c.code);
    EXPECT_EQ(c.status.message(), "m");
    EXPECT_EQ(ErrorCodeName(c.code), c.name);
    EXPECT_EQ(c.status.ToString(), std::string(c.name) + ": m");
  }
}

TEST(StatusTest, ErrorCodeNamesAreDistinct) {
  const std::vector<ErrorCode> codes = {
      ErrorCode::kOk,          ErrorCode::kInvalidArgument, ErrorCode::kParseError,
      ErrorCode::kNotFound,    ErrorCode::kIoError,         ErrorCode::kFailedPrecondition,
      ErrorCode::kUnavailable, ErrorCode::kTimeout,         ErrorCode::kNotConverged,
      ErrorCode::kUnsupported, ErrorCode::kInternal};
  for (std::size_t i = 0; i < codes.size(); ++i) {
    EXPECT_NE(ErrorCodeName(codes[i]), "Unknown");
    for (std::size_t j = i + 1; j < codes.size(); ++j) {
      EXPECT_NE(ErrorCodeName(codes[i]), ErrorCodeName(codes[j]));
    }
  }
}

TEST(StatusTest, ParseErrorNamesFileAndLine) {
  const Status status = ParseError("walk.bvh", 12, "expected ROOT");
  EXPECT_EQ(status.code(), ErrorCode::kParseError);
  EXPECT_EQ(status.message(), "walk.bvh:12: expected ROOT");
  EXPECT_EQ(status.ToString(), "ParseError: walk.bvh:12: expected ROOT");
}

TEST(StatusTest, ParseErrorLineZeroMeansWholeFile) {
  const Status status = ParseError("walk.bvh", 0, "file is empty");
  EXPECT_EQ(status.message(), "walk.bvh: file is empty");
}

TEST(StatusTest, WithContextPrependsAndKeepsCode) {
  const Status inner = ParseError("a.htr", 3, "bad number");
  const Status outer = inner.WithContext("loading take 7");
  EXPECT_EQ(outer.code(), ErrorCode::kParseError);
  EXPECT_EQ(outer.message(), "loading take 7: a.htr:3: bad number");
  // The original is unchanged.
  EXPECT_EQ(inner.message(), "a.htr:3: bad number");
  // Contexts nest outermost first.
  EXPECT_EQ(outer.WithContext("batch").message(), "batch: loading take 7: a.htr:3: bad number");
}

TEST(StatusTest, WithContextOnOkStaysOk) {
  const Status status = Status::Ok().WithContext("ignored");
  EXPECT_TRUE(status.ok());
  EXPECT_EQ(status.message(), "");
  EXPECT_EQ(status.ToString(), "OK");
}

TEST(StatusTest, StreamsToString) {
  std::ostringstream os;
  os << NotFoundError("segment 'lhand'");
  EXPECT_EQ(os.str(), "NotFound: segment 'lhand'");
}

TEST(ResultTest, HoldsValue) {
  Result<int> result(42);
  EXPECT_TRUE(result.ok());
  EXPECT_TRUE(static_cast<bool>(result));
  EXPECT_TRUE(result.status().ok());
  EXPECT_EQ(result.value(), 42);
  EXPECT_EQ(*result, 42);
  *result = 7;
  EXPECT_EQ(result.value(), 7);
}

TEST(ResultTest, HoldsError) {
  const Result<int> result(NotFoundError("no such camera"));
  EXPECT_FALSE(result.ok());
  EXPECT_FALSE(static_cast<bool>(result));
  EXPECT_EQ(result.status().code(), ErrorCode::kNotFound);
  EXPECT_EQ(result.status().message(), "no such camera");
}

TEST(ResultTest, ArrowAndMoveOut) {
  Result<std::string> result(std::string("hello"));
  EXPECT_EQ(result->size(), 5u);
  const std::string moved = std::move(result).value();
  EXPECT_EQ(moved, "hello");
}

TEST(ResultTest, MoveOnlyValue) {
  Result<std::unique_ptr<int>> result(std::make_unique<int>(3));
  ASSERT_TRUE(result.ok());
  std::unique_ptr<int> p = std::move(result).value();
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(*p, 3);
}

TEST(ResultDeathTest, ValueOnErrorAborts) {
  const Result<int> result(IoError("disk gone"));
  EXPECT_DEATH((void)result.value(), "Result::value\\(\\) on error: IoError: disk gone");
}

TEST(ResultDeathTest, DereferenceOnErrorAborts) {
  Result<std::string> result(InternalError("boom"));
  EXPECT_DEATH((void)result->size(), "on error");
  EXPECT_DEATH((void)*result, "on error");
}

TEST(ResultDeathTest, ConstructingFromOkStatusAborts) {
  EXPECT_DEATH(
      {
        Result<int> result(Status::Ok());
        (void)result;
      },
      "OK status");
}

// --- Macros -----------------------------------------------------------------

Result<int> ParsePositive(int x) {
  if (x <= 0) return InvalidArgumentError("not positive: " + std::to_string(x));
  return x;
}

Status Check(int x) {
  if (x < 0) return InvalidArgumentError("negative");
  return Status::Ok();
}

int g_steps_after_check = 0;

Status CheckTwice(int a, int b) {
  MOCAP_RETURN_IF_ERROR(Check(a));
  ++g_steps_after_check;
  MOCAP_RETURN_IF_ERROR(Check(b).WithContext("second"));
  ++g_steps_after_check;
  return Status::Ok();
}

TEST(MacroTest, ReturnIfErrorPassesOk) {
  g_steps_after_check = 0;
  EXPECT_TRUE(CheckTwice(1, 2).ok());
  EXPECT_EQ(g_steps_after_check, 2);
}

TEST(MacroTest, ReturnIfErrorStopsAtFirstError) {
  g_steps_after_check = 0;
  const Status first = CheckTwice(-1, 2);
  EXPECT_EQ(first.code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(first.message(), "negative");
  EXPECT_EQ(g_steps_after_check, 0);

  g_steps_after_check = 0;
  const Status second = CheckTwice(1, -2);
  EXPECT_EQ(second.message(), "second: negative");
  EXPECT_EQ(g_steps_after_check, 1);
}

// Two MOCAP_ASSIGN_OR_RETURN in one function (distinct temporaries), into a
// new variable and into an existing one.
Result<int> SumOfPositives(int a, int b) {
  MOCAP_ASSIGN_OR_RETURN(const int x, ParsePositive(a));
  int y = 0;
  MOCAP_ASSIGN_OR_RETURN(y, ParsePositive(b));
  return x + y;
}

TEST(MacroTest, AssignOrReturnAssigns) {
  const Result<int> sum = SumOfPositives(2, 3);
  ASSERT_TRUE(sum.ok()) << sum.status();
  EXPECT_EQ(*sum, 5);
}

TEST(MacroTest, AssignOrReturnPropagatesError) {
  const Result<int> first = SumOfPositives(-4, 3);
  ASSERT_FALSE(first.ok());
  EXPECT_EQ(first.status().code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(first.status().message(), "not positive: -4");

  const Result<int> second = SumOfPositives(4, 0);
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.status().message(), "not positive: 0");
}

// The macro works in a function returning Status, too.
Status UseMoveOnly(bool fail, int* out) {
  auto make = [fail]() -> Result<std::unique_ptr<int>> {
    if (fail) return UnsupportedError("no");
    return std::make_unique<int>(9);
  };
  MOCAP_ASSIGN_OR_RETURN(std::unique_ptr<int> p, make());
  *out = *p;
  return Status::Ok();
}

TEST(MacroTest, AssignOrReturnInStatusFunctionWithMoveOnlyValue) {
  int out = 0;
  EXPECT_TRUE(UseMoveOnly(false, &out).ok());
  EXPECT_EQ(out, 9);
  out = 0;
  const Status status = UseMoveOnly(true, &out);
  EXPECT_EQ(status.code(), ErrorCode::kUnsupported);
  EXPECT_EQ(out, 0);
}

TEST(StatusTest, FactoriesGiveTheirCodes) {
  EXPECT_EQ(UnavailableError("gone").code(), ErrorCode::kUnavailable);
  EXPECT_EQ(TimeoutError("late").code(), ErrorCode::kTimeout);
  EXPECT_EQ(NotConvergedError("no").code(), ErrorCode::kNotConverged);
  EXPECT_EQ(NotConvergedError("cost still falling").ToString(), "NotConverged: cost still falling");
}

TEST(CheckDeathTest, AFailedCheckNamesTheConditionTheMessageAndWhere) {
  EXPECT_DEATH(MOCAP_CHECK(1 + 1 == 3, "arithmetic " + std::to_string(42)),
               "status_test.cc:[0-9]+: check failed: 1 \\+ 1 == 3: arithmetic 42");
}

TEST(CheckTest, APassingCheckDoesNotBuildItsMessage) {
  int built = 0;
  auto message = [&] {
    ++built;
    return std::string("never");
  };
  MOCAP_CHECK(2 + 2 == 4, message());
  EXPECT_EQ(built, 0);
}

}  // namespace
}  // namespace mocap
