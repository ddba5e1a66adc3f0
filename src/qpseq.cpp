#include "qpseq.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace mpc::sim {
namespace {

// Parses every remaining number of a record with strtod (which, unlike
// operator>>, accepts "inf" and "-inf").
bool parseNumbers(const std::string& line, std::size_t start, std::vector<double>& out) {
  out.clear();
  const char* p = line.c_str() + start;
  for (;;) {
    while (*p == ' ' || *p == '\t' || *p == '\r') ++p;
    if (*p == '\0') return true;
    char* end = nullptr;
    errno = 0;
    const double value = std::strtod(p, &end);
    if (end == p) return false;
    out.push_back(value);
    p = end;
  }
}

Eigen::VectorXd toVector(const std::vector<double>& v) {
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

Eigen::MatrixXd toRowMajor(const std::vector<double>& v, Eigen::Index rows, Eigen::Index cols) {
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index i = 0; i < rows; ++i) {
    for (Eigen::Index j = 0; j < cols; ++j) m(i, j) = v[static_cast<std::size_t>(i * cols + j)];
  }
  return m;
}

}  // namespace

QpSequence readQpSequence(const std::string& path) {
  QpSequence seq;
  std::ifstream in(path);
  if (!in) {
    seq.error = path + ": cannot open";
    return seq;
  }
  std::string line;
  int line_no = 0;
  auto fail = [&](const std::string& what) {
    seq.error = path + ":" + std::to_string(line_no) + ": " + what;
    return seq;
  };
  if (!std::getline(in, line) || line.rfind("qpseq 1", 0) != 0) {
    line_no = 1;
    return fail("missing header 'qpseq 1'");
  }
  ++line_no;
  QpProblem current;
  bool open = false;
  Eigen::Index n = 0;
  Eigen::Index m = 0;
  std::vector<double> values;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line[0] == '#') continue;
    const std::size_t space = line.find(' ');
    const std::string key = line.substr(0, space);
    const std::size_t rest = space == std::string::npos ? line.size() : space + 1;
    if (key == "problem") {
      std::istringstream words(line);
      std::string word, nword, mword;
      long long k = 0, nn = 0, mm = 0;
      if (!(words >> word >> k >> nword >> nn >> mword >> mm) || nword != "n" || mword != "m" ||
          nn <= 0 || mm < 0) {
        return fail("malformed problem line");
      }
      if (open) return fail("problem without end");
      current = QpProblem{};
      current.index = static_cast<int>(k);
      n = nn;
      m = mm;
      current.A.resize(m, n);
      current.lA.resize(m);
      current.uA.resize(m);
      current.lb = Eigen::VectorXd::Constant(n, -std::numeric_limits<double>::infinity());
      current.ub = Eigen::VectorXd::Constant(n, std::numeric_limits<double>::infinity());
      open = true;
      continue;
    }
    if (!open) return fail("record '" + key + "' outside a problem");
    if (key == "end") {
      if (current.H.size() != n * n || current.f.size() != n) return fail("problem lacks H or f");
      seq.problems.push_back(std::move(current));
      open = false;
      continue;
    }
    if (!parseNumbers(line, rest, values)) return fail("bad number in '" + key + "'");
    auto expect = [&](std::size_t count) { return values.size() == count; };
    const auto nn = static_cast<std::size_t>(n);
    const auto mm = static_cast<std::size_t>(m);
    if (key == "H") {
      if (!expect(nn * nn)) return fail("H needs n*n values");
      current.H = toRowMajor(values, n, n);
    } else if (key == "f") {
      if (!expect(nn)) return fail("f needs n values");
      current.f = toVector(values);
    } else if (key == "c") {
      if (!expect(1)) return fail("c needs one value");
      current.c = values[0];
    } else if (key == "A") {
      if (!expect(mm * nn)) return fail("A needs m*n values");
      current.A = toRowMajor(values, m, n);
    } else if (key == "lA" || key == "uA") {
      if (!expect(mm)) return fail(key + " needs m values");
      (key == "lA" ? current.lA : current.uA) = toVector(values);
    } else if (key == "lb" || key == "ub") {
      if (!expect(nn)) return fail(key + " needs n values");
      (key == "lb" ? current.lb : current.ub) = toVector(values);
    } else if (key == "x") {
      if (!expect(nn)) return fail("x needs n values");
      current.x = toVector(values);
    } else if (key == "objective") {
      if (!expect(1)) return fail("objective needs one value");
      current.objective = values[0];
    } else {
      return fail("unknown record '" + key + "'");
    }
  }
  if (open) return fail("file ends inside a problem");
  return seq;
}

namespace {

void writeRecord(std::ostream& out, const char* key, const double* values, Eigen::Index count) {
  out << key;
  char buffer[32];
  for (Eigen::Index i = 0; i < count; ++i) {
    const double v = values[i];
    if (std::isinf(v)) {
      out << (v > 0 ? " inf" : " -inf");
    } else {
      std::snprintf(buffer, sizeof buffer, " %.17g", v);
      out << buffer;
    }
  }
  out << '\n';
}

}  // namespace

void writeQpProblem(std::ostream& out, const QpProblem& p) {
  const Eigen::Index n = p.H.rows();
  const Eigen::Index m = p.A.rows();
  out << "problem " << p.index << " n " << n << " m " << m << '\n';
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> h = p.H, a = p.A;
  writeRecord(out, "H", h.data(), h.size());
  writeRecord(out, "f", p.f.data(), n);
  if (p.c != 0.0) writeRecord(out, "c", &p.c, 1);
  writeRecord(out, "A", a.data(), a.size());
  writeRecord(out, "lA", p.lA.data(), m);
  writeRecord(out, "uA", p.uA.data(), m);
  writeRecord(out, "lb", p.lb.data(), n);
  writeRecord(out, "ub", p.ub.data(), n);
  if (p.x) writeRecord(out, "x", p.x->data(), n);
  if (p.objective) writeRecord(out, "objective", &*p.objective, 1);
  out << "end\n";
}

}  // namespace mpc::sim
