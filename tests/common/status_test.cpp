// Status (Result<void>) and Result<T>: the one error convention of the code base.
#include "core/status.hpp"

#include <gtest/gtest.h>

#include <string>

namespace terraloc {
namespace {

Status check_positive(int x) {
  if (x <= 0) return Error{"x must be > 0"};
  return Status::Ok();
}

TEST(Status, DefaultAndOkAreSuccessWithAnEmptyMessage) {
  const Status a;
  const Status b = Status::Ok();
  EXPECT_TRUE(a.ok());
  EXPECT_TRUE(b);
  EXPECT_EQ(b.error(), "");
}

TEST(Status, AnErrorIsAFailureThatKeepsItsMessageByteForByte) {
  const Status s = check_positive(0);
  EXPECT_FALSE(s.ok());
  EXPECT_FALSE(s);
  EXPECT_EQ(s.error(), "x must be > 0");
  EXPECT_TRUE(check_positive(1));
}

TEST(Status, AnErrorWithAnEmptyMessageIsStillAFailure) {
  const Status s = Error{""};
  EXPECT_FALSE(s);
  EXPECT_EQ(s.error(), "");
}

TEST(Status, PropagatesThroughAResultOfAValue) {
  auto twice = [](int x) -> Result<int> {
    if (const Status s = check_positive(x); !s) return Error{"twice: " + s.error()};
    return 2 * x;
  };
  EXPECT_EQ(*twice(3), 6);
  const Result<int> bad = twice(-1);
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error(), "twice: x must be > 0");
}

TEST(Status, IsCopyableAndAssignable) {
  Status s;
  s = check_positive(-2);
  const Status copy = s;
  EXPECT_FALSE(copy);
  EXPECT_EQ(copy.error(), s.error());
  s = Status::Ok();
  EXPECT_TRUE(s);
}

TEST(Result, HoldsAValueOrAnError) {
  const Result<std::string> v = std::string("road");
  ASSERT_TRUE(v);
  EXPECT_EQ(*v, "road");
  EXPECT_EQ(v->size(), 4u);
  const Result<std::string> e = Error{"no road"};
  EXPECT_FALSE(e.ok());
  EXPECT_EQ(e.error(), "no road");
}

}  // namespace
}  // namespace terraloc
