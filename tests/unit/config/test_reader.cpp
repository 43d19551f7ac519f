// The one TOML reader: every error as file:line:col: key: reason, all at once and in file order;
// unknown keys; defaults, ranges and units from the key's declaration; nested tables and arrays
// of tables; the documentation texts --list-kinds prints.
#include <gtest/gtest.h>

#include "config/reader/reader.hpp"

namespace trolley::config {
namespace {

struct Parsed {
  Errors errors{"f.toml"};
  std::optional<Document> doc;
  explicit Parsed(std::string_view text) { doc = Document::parse(text, "f.toml", errors); }
};

TEST(ConfigReader, EveryErrorAtOnceWithLineAndColumn) {
  Parsed p(
      "a = \"x\"\n"               // 1:5 wrong type
      "b = 1000\n"                // 2:5 out of range
      "[t]\n"
      "c = 2.5\n"                 // 4:5 an integer key
      "typo = 1\n"                // 5:1 unknown
      "[[list]]\n"
      "d = \"blue\"\n");          // 7:5 not a choice; list[0] misses e (6:1)
  ASSERT_TRUE(p.doc);
  Table root(p.doc->root(), "", p.errors);
  double a = 0;
  int b = 0;
  root.get(Key::number("a"), a);
  root.get(Key::integer("b").range(0, 100), b);
  root.table(Key::table("t"), [](Table& t) {
    int64_t c = 0;
    t.get(Key::integer("c"), c);
  });
  root.tables(Key::tables("list"), [](Table& t, size_t) {
    std::string d;
    t.get(Key::choice("d", {"red", "green"}), d);
    t.get(Key::string("e").need(), d);
  });
  root.finish();
  EXPECT_EQ(p.errors.text(),
            "f.toml:1:5: a: must be a number\n"
            "f.toml:2:5: b: out of range (0..100)\n"
            "f.toml:4:5: t.c: must be an integer\n"
            "f.toml:5:1: t.typo: unknown key\n"
            "f.toml:6:1: list[0].e: missing (required)\n"
            "f.toml:7:5: list[0].d: unknown value \"blue\" (expected one of: \"red\", \"green\")");
  EXPECT_EQ(a, 0.0);  // a bad value leaves the caller's value alone
  EXPECT_EQ(b, 0);
}

TEST(ConfigReader, DefaultsAndUnits) {
  Parsed p("timeout_ms = 250\nsize_mib = 2\n");
  ASSERT_TRUE(p.doc);
  Table root(p.doc->root(), "", p.errors);
  std::chrono::nanoseconds timeout{0}, absent{0};
  root.get(Key::number("timeout_ms", unit::ms), timeout);
  root.get(Key::number("other_ms", unit::ms).def(1500.0), absent);
  double bytes = 0;
  root.get_base(Key::number("size_mib", unit::mib), bytes);
  bool flag = false;
  root.get(Key::boolean("flag").def(true), flag);
  int n = 3;
  root.get(Key::integer("n"), n);  // no default: the caller's value stays
  root.finish();
  EXPECT_TRUE(p.errors.empty()) << p.errors.text();
  EXPECT_EQ(timeout, std::chrono::milliseconds(250));
  EXPECT_EQ(absent, std::chrono::milliseconds(1500));
  EXPECT_EQ(bytes, 2.0 * 1024 * 1024);
  EXPECT_TRUE(flag);
  EXPECT_EQ(n, 3);
}

TEST(ConfigReader, ArraysAndBounds) {
  Parsed p("v = [1, 2]\nw = [0.5, -20]\nx = 0\n");
  ASSERT_TRUE(p.doc);
  Table root(p.doc->root(), "", p.errors);
  std::array<double, 3> v{};
  std::vector<double> w;
  double x = 1;
  root.get(Key::array("v", Type::NumberArray), v);
  root.get(Key::array("w", Type::NumberArray).range(-10, 10), w);
  root.get(Key::number("x").above(0), x);
  root.finish();
  EXPECT_EQ(p.errors.text(),
            "f.toml:1:5: v: must have 3 items\n"
            "f.toml:2:11: w: item out of range (-10..10)\n"
            "f.toml:3:5: x: must be > 0");
}

TEST(ConfigReader, SyntaxErrorAndMissingFile) {
  Parsed p("[t\n");
  EXPECT_FALSE(p.doc);
  ASSERT_EQ(p.errors.size(), 1u);
  EXPECT_EQ(p.errors.lines()[0].rfind("f.toml:1:", 0), 0u) << p.errors.text();
  Errors e("/nonexistent/x.toml");
  std::string text;
  EXPECT_FALSE(read_file("/nonexistent/x.toml", text, e));
  EXPECT_EQ(e.text().rfind("/nonexistent/x.toml: cannot read: ", 0), 0u) << e.text();
}

TEST(ConfigReader, DocumentationTexts) {
  EXPECT_EQ(default_text(Key::number("r", unit::hz).def(20.0)), "20");
  EXPECT_EQ(default_text(Key::string("s").def(std::string("tcp"))), "\"tcp\"");
  EXPECT_EQ(default_text(Key::boolean("b")), "");
  EXPECT_EQ(range_text(Key::number("r").range(5, 1000)), "5..1000");
  EXPECT_EQ(range_text(Key::number("r").above(0)), "> 0");
  EXPECT_EQ(range_text(Key::choice("c", {"a", "b"})), "\"a\", \"b\"");
  EXPECT_EQ(range_text(Key::array("l", Type::IntegerArray).items(4, 4).range(0, 1023)), "4 items, each 0..1023");
}

TEST(ConfigReader, PlainNames) {
  EXPECT_TRUE(is_plain_name("gps0"));
  EXPECT_FALSE(is_plain_name(".."));
  EXPECT_FALSE(is_plain_name("a/b"));
  EXPECT_FALSE(is_plain_name(std::string(65, 'a')));
}

}  // namespace
}  // namespace trolley::config
