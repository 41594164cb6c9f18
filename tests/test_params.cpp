#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "cases/builder.hpp"
#include "cases/case_type.hpp"
#include "cases/params.hpp"

namespace granmps {
namespace {

namespace fs = std::filesystem;

const fs::path source_dir = GRANMPS_SOURCE_DIR;

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// The message of the CaseError that parsing (and building) the case throws, or "".
std::string case_error(const std::string& text, const std::vector<std::string>& sets = {}) {
  try {
    parse_case_text(text, "test.toml", sets);
  } catch (const CaseError& e) {
    return e.what();
  }
  return "";
}

// Builds the case in its dimension (cases/builder.hpp); returns the number of particles.
std::size_t build(const CaseParams& p) {
  return check_build(p).total;
}

TEST(CaseReference, DocsMatchTheParser) {
  const std::string expected = case_reference_markdown();
  const std::string actual = read_text(source_dir / "docs/case-reference.md");
  if (actual == expected) return;
  // Point at the first line that differs.
  const auto lines = [](const std::string& text) {
    std::vector<std::string> v;
    std::istringstream in(text);
    for (std::string l; std::getline(in, l);) v.push_back(l);
    return v;
  };
  const auto a = lines(actual), e = lines(expected);
  std::size_t i = 0;
  while (i < a.size() && i < e.size() && a[i] == e[i]) ++i;
  const auto at = [&](const std::vector<std::string>& v) {
    return i < v.size() ? "\"" + v[i] + "\"" : std::string("the end");
  };
  ADD_FAILURE() << "docs/case-reference.md does not match case_keys() in src/cases/params.cpp "
                   "(line "
                << i + 1 << ": the file has " << at(a) << ", the parser gives " << at(e)
                << "). Regenerate it with scripts/gen_case_reference.sh (build/release/granmps "
                   "reference > docs/case-reference.md) and commit it.";
}

TEST(CaseReference, ListsEveryKeyOnce) {
  const std::string md = case_reference_markdown();
  for (const auto& s : case_keys()) {
    std::string key = s.key;
    if (const auto b = key.find("[]"); b != std::string::npos) key.replace(b, 2, "[N]");
    const std::string row = "| `" + key + "` |";
    EXPECT_TRUE(contains(md, row)) << key;
    EXPECT_EQ(md.find(row), md.rfind(row)) << key << " is listed twice";
  }
}

// A value inside the key's range: the first choice, the middle of a closed range.
std::string valid_value(const KeySpec& s) {
  double v = 1.0;
  if (std::isfinite(s.min) && std::isfinite(s.max))
    v = 0.5 * (s.min + s.max);
  else if (std::isfinite(s.min))
    v = s.min + 1.0;
  else if (std::isfinite(s.max))
    v = s.max - 1.0;
  switch (s.type) {
    case ValueType::number:
      return format_value(v);
    case ValueType::integer:
      return format_value(static_cast<long long>(std::ceil(v)));
    case ValueType::boolean:
      return "false";
    case ValueType::string:
      return format_value(s.choices.empty() ? "x" : s.choices.front());
    case ValueType::numbers:
      return format_value(std::vector<double>{v, v});
  }
  return "";
}

TEST(CaseParams, AcceptsEveryKeyOfTheReference) {
  // One case that sets every key, table by table in the order of the reference.
  std::vector<std::pair<std::string, std::string>> tables;  // header, lines
  for (const auto& s : case_keys()) {
    const std::string table = s.key.substr(0, s.key.rfind('.'));
    const std::string header = table == "block[]" ? "[[block]]" : "[" + table + "]";
    auto it = std::find_if(tables.begin(), tables.end(),
                           [&](const auto& t) { return t.first == header; });
    if (it == tables.end()) it = tables.insert(tables.end(), {header, ""});
    it->second += s.key.substr(s.key.rfind('.') + 1) + " = " + valid_value(s) + "\n";
  }
  std::string text;
  for (const auto& [header, lines] : tables) text += header + "\n" + lines;
  CaseParams p;
  ASSERT_NO_THROW(p = parse_case_text(text, "every_key.toml")) << text;
  for (const auto& s : case_keys()) {
    std::string key = s.key;
    if (const auto b = key.find("[]"); b != std::string::npos) key.replace(b, 2, "[0]");
    ASSERT_TRUE(p.settings.count(key)) << key;
    EXPECT_EQ(p.settings.at(key).origin, "file") << key;
  }
  for (const auto& [key, setting] : p.settings) EXPECT_NE(find_key_spec(key), nullptr) << key;
}

TEST(CaseParams, RejectsWhatTheReferenceDoesNotList) {
  const std::string base =
      "[case]\ntype = \"tank\"\nend_time = 1.0\n[tank]\nlength = 1.0\n"
      "[[block]]\nx = [0.0, 0.5]\ny = [0.0, 0.5]\n[numerics]\nspacing = 0.1\n";
  ASSERT_EQ(case_error(base), "");
  EXPECT_TRUE(contains(case_error(base + "spacingg = 0.1\n"),
                       "test.toml:11: numerics.spacingg = 0.1: unknown key (did you mean "
                       "numerics.spacing?)"));
  EXPECT_TRUE(contains(case_error(base + "density = 1.0\n"), "did you mean material.density?"));
  EXPECT_TRUE(contains(case_error(base + "[foo]\n"), "test.toml:11: unknown table [foo]"));
  EXPECT_TRUE(contains(case_error(base + "[numerics.sub]\nx = 1\n"), "unknown table"));
  EXPECT_TRUE(contains(case_error(base + "[[output]]\nvtu = true\n"), "unknown array of tables"));
  // A quoted name with a dot is one key, not a dotted path.
  EXPECT_TRUE(contains(case_error("\"numerics.spacing\" = 0.1\n" + base), "unknown key"));
  EXPECT_TRUE(contains(case_error(base, {"numerics.spacingg=0.1"}),
                       "--set numerics.spacingg=0.1: unknown key numerics.spacingg"));
  EXPECT_TRUE(contains(case_error(base, {"block[1].x=[0.0, 0.5]"}), "block[1].x is not a key"));
  EXPECT_TRUE(contains(case_error(base, {"block[].x=[0.0, 0.5]"}), "block[].x is not a key"));
  EXPECT_TRUE(contains(case_error(base, {"numerics.spacing"}), "expected key=value"));
}

TEST(CaseParams, OverridesTakeTomlValuesOrBareWords) {
  const std::string base =
      "[case]\ntype = \"tank\"\nend_time = 1.0\n[tank]\nlength = 1.0\n"
      "[[block]]\nx = [0.0, 0.5]\ny = [0.0, 0.5]\n[numerics]\nspacing = 0.1\n";
  const CaseParams p =
      parse_case_text(base, "test.toml",
                      {"numerics.spacing = 0.05", "material.rheology=mu_i", "case.name=my case",
                       "block[0].x=[0, 0.25]", "numerics.ppe_max_iterations=10"});
  EXPECT_EQ(p.number("numerics.spacing"), 0.05);
  EXPECT_EQ(p.settings.at("numerics.spacing").origin, "--set");
  EXPECT_EQ(p.string("material.rheology"), "mu_i");
  EXPECT_EQ(p.string("case.name"), "my case");
  EXPECT_EQ(p.numbers("block[0].x"), (std::vector<double>{0.0, 0.25}));
  EXPECT_EQ(p.integer("numerics.ppe_max_iterations"), 10);
}

TEST(CaseParams, RejectsNonFiniteNumbers) {
  const std::string base =
      "[case]\ntype = \"tank\"\nend_time = 1.0\n[tank]\nlength = 1.0\n"
      "[[block]]\nx = [0.0, 0.5]\ny = [0.0, 0.5]\n[numerics]\n";
  for (const std::string v : {"inf", "-inf", "nan", "+inf"}) {
    EXPECT_TRUE(
        contains(case_error(base + "spacing = " + v + "\n"),
                 "numerics.spacing = " + v.substr(v[0] == '+') + ": must be a finite number"))
        << v << ": " << case_error(base + "spacing = " + v + "\n");
    EXPECT_TRUE(contains(case_error(base + "spacing = 0.1\n", {"numerics.spacing=" + v}),
                         "--set: numerics.spacing"))
        << v;
  }
  EXPECT_TRUE(contains(case_error(base + "spacing = 0.1\n[[block]]\nx = [0.0, inf]\n"),
                       "block[1].x = [0.0, inf]: must be a finite number"));
}

// The resolved case must be a case file that gives the same settings, for every key that applies.
void expect_round_trip(const CaseParams& p) {
  const std::string text = p.to_toml();
  CaseParams q;
  ASSERT_NO_THROW(q = parse_case_text(text, "resolved.toml")) << text;
  for (const auto& [key, s] : p.settings) {
    if (!p.applies(key)) {
      EXPECT_FALSE(q.given(key)) << key << " does not apply but is printed:\n" << text;
      continue;
    }
    ASSERT_TRUE(q.settings.count(key)) << key << " is not printed:\n" << text;
    EXPECT_TRUE(q.settings.at(key).value == s.value)
        << key << ": " << format_value(q.settings.at(key).value) << " != " << format_value(s.value);
  }
  for (const auto& [key, s] : q.settings) EXPECT_TRUE(p.settings.count(key)) << key;
  EXPECT_EQ(build(q), build(p));
}

TEST(CaseParams, ResolvedShippedCasesRoundTrip) {
  int cases = 0;
  for (const auto& entry : fs::directory_iterator(source_dir / "cases")) {
    if (entry.path().extension() != ".toml") continue;
    SCOPED_TRACE(entry.path().string());
    const CaseParams p = parse_case(entry.path().string());
    expect_round_trip(p);
    const std::string text = p.to_toml();
    const std::string& type = p.string("case.type");
    EXPECT_EQ(contains(text, "[column]"), type == "column") << text;
    EXPECT_EQ(contains(text, "[incline]"), type == "incline") << text;
    EXPECT_EQ(contains(text, "[[block]]\nx = "), type == "tank") << text;
    const bool granular = p.string("material.rheology") == "mu_i";
    EXPECT_EQ(contains(text, "mu_s") && contains(text, "grain_density"), granular) << text;
    ++cases;
  }
  EXPECT_GE(cases, 2);
}

// Issue #23: a case file that gives only the spacing gets the operators its case type was
// validated with, shown with that origin; the file and --set still win.
TEST(CaseParams, CaseTypesDefaultToTheirValidatedOperators) {
  const std::string column =
      "[case]\ntype = \"column\"\nend_time = 1.0\n[column]\naspect_ratio = 2.0\nlength = "
      "0.05\n[material]\nrheology = \"mu_i\"\n[numerics]\nspacing = 0.005\n";
  const CaseParams p = parse_case_text(column, "column.toml");
  EXPECT_EQ(p.string("numerics.gradient"), "minimum");
  EXPECT_EQ(p.string("numerics.divergence"), "plain");
  EXPECT_FALSE(p.given("numerics.gradient"));
  EXPECT_TRUE(contains(p.to_toml(), "gradient = \"minimum\"  # default for column cases\n"))
      << p.to_toml();
  EXPECT_EQ(parse_case_text(column, "column.toml", {"numerics.gradient=corrected"})
                .string("numerics.gradient"),
            "corrected");
  const std::string incline =
      "[case]\ntype = \"incline\"\nend_time = 1.0\n[incline]\nangle = 25.0\ndepth = 0.02\n"
      "[material]\nrheology = \"mu_i\"\n[numerics]\nspacing = 0.002\nshifting = 0.0\n";
  const CaseParams q = parse_case_text(incline, "incline.toml");
  EXPECT_EQ(q.string("numerics.gradient"), "corrected_minimum");
  EXPECT_EQ(q.number("numerics.shifting"), 0.0);  // the file's value
  // Every case type's default names a key of the table with a value that key accepts.
  for (const CaseType* t : case_types())
    for (const auto& [key, value] : t->defaults) {
      const KeySpec* spec = find_key_spec(key);
      ASSERT_NE(spec, nullptr) << t->name << ": " << key;
      ASSERT_TRUE(spec->default_value.has_value()) << key;
      EXPECT_EQ(value.index(), spec->default_value->index()) << t->name << ": " << key;
      if (const auto* name = std::get_if<std::string>(&value); name && !spec->choices.empty()) {
        EXPECT_NE(std::find(spec->choices.begin(), spec->choices.end(), *name), spec->choices.end())
            << t->name << ": " << key << " = " << *name;
      }
    }
}

TEST(CaseParams, ResolvedCasePrintsOnlyWhatApplies) {
  const std::string column =
      "[case]\ntype = \"column\"\nend_time = 1.0\nname = \"a \\\"quoted\\\" \\\\ name\"\n"
      "[column]\naspect_ratio = 2.0\nlength = 0.05\n"
      "[material]\nrheology = \"mu_i\"\nviscosity = 0.01\n[numerics]\nspacing = 0.005\n";
  const CaseParams p = parse_case_text(column, "column.toml", {"material.mu_2=0.7"});
  expect_round_trip(p);
  const std::string text = p.to_toml();
  EXPECT_TRUE(contains(text, "[column]\naspect_ratio = 2.0  # file\nlength = 0.05  # [m] file\n"))
      << text;
  EXPECT_TRUE(contains(text, "mu_2 = 0.7  # --set\n")) << text;
  EXPECT_TRUE(contains(text, "mu_s = 0.38186  # default\n")) << text;
  EXPECT_TRUE(contains(text, "#   material.viscosity = 0.01  # file\n")) << text;
  EXPECT_FALSE(contains(text, "\nviscosity = 0.01") || contains(text, "\ndensity =") ||
               contains(text, "[incline]") || contains(text, "[[block]]"))
      << text;

  const std::string incline =
      "[case]\ntype = \"incline\"\nend_time = 1.0\n[incline]\nangle = 25.0\ndepth = 0.02\n"
      "[tank]\nlength = 1.0\n[material]\nrheology = \"mu_i\"\n[numerics]\nspacing = 0.002\n";
  const CaseParams q = parse_case_text(incline, "incline.toml");
  expect_round_trip(q);
  EXPECT_TRUE(contains(q.to_toml(), "[incline]\nangle = 25.0  # [deg] file\n")) << q.to_toml();
  EXPECT_TRUE(contains(q.to_toml(), "#   tank.length = 1.0  # file\n")) << q.to_toml();
  EXPECT_FALSE(contains(q.to_toml(), "[tank]") || contains(q.to_toml(), "[column]")) << q.to_toml();

  const std::string tank3d =
      "[case]\ntype = \"tank\"\ndimension = 3\nend_time = 1.0\n[tank]\nlength = 0.1\n"
      "[[block]]\nx = [0.0, 0.05]\ny = [0.0, 0.05]\nz = [0.0, 0.04]\n"
      "[[block]]\nx = [0.05, 0.1]\ny = [0.0, 0.02]\n[numerics]\nspacing = 0.01\n";
  const CaseParams r = parse_case_text(tank3d, "tank3d.toml", {"block[1].y=[0.0, 0.03]"});
  expect_round_trip(r);
  EXPECT_TRUE(contains(r.to_toml(),
                       "\n[[block]]\nx = [0.05, 0.1]  # [m] file\ny = [0.0, 0.03]  "
                       "# [m] --set\n"))
      << r.to_toml();
}

TEST(BadCases, EachIsRejectedWithAClearMessage) {
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(source_dir / "tests/bad_cases"))
    if (entry.is_regular_file()) files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  int checked = 0;
  for (const auto& file : files) {
    SCOPED_TRACE(file.string());
    // "# expect: SUBSTRING", then "# set: key=value" lines for the overrides.
    std::istringstream in(read_text(file));
    std::string line;
    std::getline(in, line);
    ASSERT_TRUE(line.starts_with("# expect: ")) << "the first line must be # expect: <substring>";
    const std::string expected = line.substr(10);
    std::vector<std::string> sets;
    while (std::getline(in, line) && line.starts_with("# set: ")) sets.push_back(line.substr(7));
    std::string message;
    try {
      build(parse_case(file.string(), sets));
    } catch (const CaseError& e) {
      message = e.what();
    }
    ++checked;
    if (message.empty()) {
      ADD_FAILURE() << "accepted";
      continue;
    }
    EXPECT_TRUE(contains(message, expected)) << message;
    EXPECT_TRUE(contains(message, file.string()) || (!sets.empty() && contains(message, "--set")))
        << "does not say where: " << message;
    EXPECT_FALSE(contains(message, "\n")) << "not one line: " << message;
  }
  std::printf("checked %d bad case files\n", checked);
  EXPECT_GE(checked, 25);
}

// numerics.position_jitter: a seeded realisation of the lattice (the ensembles of docs/method.md,
// Distributed runs). Each material particle moves by at most the amplitude per component, the
// walls stay, the same seed gives the same bits and another seed another lattice.
TEST(CaseBuild, PositionJitterIsSeededBoundedAndOnlyMovesTheMaterial) {
  const std::string file = (source_dir / "cases" / "column_a1.25.toml").string();
  struct Lattice {
    std::vector<Vec<2>> x;
    std::vector<std::int32_t> kind;
  };
  const auto build = [&](std::vector<std::string> sets) {
    sets.push_back("numerics.spacing=5e-3");
    ParticleSet<2> ps;
    build_case<2>(parse_case(file, sets), ps);
    return Lattice{ps.position(), ps.kind()};
  };
  const Lattice lattice = build({});
  const Lattice a = build({"numerics.position_jitter=1e-3", "numerics.jitter_seed=7"});
  const Lattice b = build({"numerics.position_jitter=1e-3", "numerics.jitter_seed=7"});
  const Lattice c = build({"numerics.position_jitter=1e-3", "numerics.jitter_seed=8"});
  ASSERT_EQ(a.x.size(), lattice.x.size());
  double largest = 0.0, mean = 0.0;
  std::size_t material = 0, differ = 0;
  for (std::size_t i = 0; i < a.x.size(); ++i) {
    for (int k = 0; k < 2; ++k) {
      const double d = std::abs(a.x[i][k] - lattice.x[i][k]);
      EXPECT_EQ(a.x[i][k], b.x[i][k]);
      if (!is_fluid(a.kind[i])) {
        EXPECT_EQ(d, 0.0) << "a wall particle moved";
        continue;
      }
      largest = std::max(largest, d);
      mean += d;
      differ += a.x[i][k] != c.x[i][k] ? 1 : 0;
    }
    material += is_fluid(a.kind[i]) ? 1 : 0;
  }
  mean /= 2.0 * static_cast<double>(material);
  const double amplitude = 1e-3 * 5e-3;
  EXPECT_LE(largest, amplitude);
  // Uniform in [-A, A]: the mean |d| is A/2; over 2 x 130 draws its standard error is
  // A/sqrt(12 x 260) = 0.018 A, so 0.1 A is a bar of more than 5 standard errors.
  EXPECT_NEAR(mean, 0.5 * amplitude, 0.1 * amplitude);
  EXPECT_EQ(differ, 2 * material);
}

}  // namespace
}  // namespace granmps
