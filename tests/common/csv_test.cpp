// CSV writer: cells against hand-written expected text, quoting, and a failing stream reported.
#include "common/csv.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <sstream>

namespace mhgame::csv {
namespace {

TEST(Csv, HeaderAndRowsAreCommaSeparatedLines) {
  std::ostringstream os;
  Writer w(os);
  w.header({"t", "status", "players"});
  w.cell(0.5).cell("Converged").cell(3);
  w.endRow();
  w.cell(1.0).cell("").cell(size_t{12});
  w.endRow();
  EXPECT_EQ(os.str(), "t,status,players\n0.5,Converged,3\n1,,12\n");
  EXPECT_TRUE(w.ok());
}

TEST(Csv, NumbersHaveNineSignificantDigitsInTheShortestFormat) {
  std::ostringstream os;
  Writer w(os);
  w.cell(0.1).cell(1.0 / 3.0).cell(123456789.25).cell(1234567890.0).cell(1e-12).cell(-2.5e-5);
  w.cell(-0.0).cell(std::numeric_limits<double>::infinity()).cell(-42).cell(7L);
  w.endRow();
  EXPECT_EQ(os.str(), "0.1,0.333333333,123456789,1.23456789e+09,1e-12,-2.5e-05,-0,inf,-42,7\n");
}

TEST(Csv, PrecisionIsTheWritersOwn) {
  std::ostringstream os;
  Writer w(os, 3);
  w.cell(3.14159).cell(2.0).cell(1234.5);
  w.endRow();
  EXPECT_EQ(os.str(), "3.14,2,1.23e+03\n");
}

TEST(Csv, TextWithACommaQuoteOrLineBreakIsQuoted) {
  EXPECT_EQ(quoted("plain text: a b"), "plain text: a b");
  EXPECT_EQ(quoted("a,b"), "\"a,b\"");
  EXPECT_EQ(quoted("say \"hi\""), "\"say \"\"hi\"\"\"");
  EXPECT_EQ(quoted("two\nlines"), "\"two\nlines\"");
  EXPECT_EQ(quoted(""), "");
  std::ostringstream os;
  Writer w(os);
  w.cell("x,y").cell(std::string("q\"")).cell("ok");
  w.endRow();
  EXPECT_EQ(os.str(), "\"x,y\",\"q\"\"\",ok\n");
}

TEST(Csv, AFailingStreamIsReported) {
  std::ostringstream os;
  Writer w(os);
  w.cell(1.0);
  EXPECT_TRUE(w.ok());
  os.setstate(std::ios::badbit);  // as a full disk leaves a file stream
  w.cell(2.0);
  w.endRow();
  EXPECT_FALSE(w.ok());
  EXPECT_EQ(os.str(), "1");  // nothing reached the stream after the failure
}

}  // namespace
}  // namespace mhgame::csv
