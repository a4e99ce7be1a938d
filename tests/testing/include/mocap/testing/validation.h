// Tests of Validate* functions: each checked field, made invalid on its own,
// gives an error whose message names it.
#pragma once

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <functional>
#include <string>
#include <vector>

#include "mocap/core/status.h"

namespace mocap::testing {

template <typename Value>
struct SpoiledField {
  std::string named;                  // what the error message must contain
  std::function<void(Value&)> spoil;  // makes `named` invalid
};

// `validate(valid)` succeeds, and fails naming the field for every case.
template <typename Value, typename Validate>
void ExpectErrorsNameFields(const Value& valid, Validate validate,
                            const std::vector<SpoiledField<Value>>& cases) {
  const Status valid_status = validate(valid);
  ASSERT_TRUE(valid_status.ok()) << valid_status;
  for (const SpoiledField<Value>& c : cases) {
    Value value = valid;
    c.spoil(value);
    const Status status = validate(value);
    EXPECT_FALSE(status.ok()) << "spoiled " << c.named;
    EXPECT_THAT(status.message(), ::testing::HasSubstr(c.named)) << "spoiled " << c.named;
  }
}

}  // namespace mocap::testing
