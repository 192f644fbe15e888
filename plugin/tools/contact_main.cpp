// quadgrasp_contact: stage 7's numbers from the command line (docs/method.md, "Contact and
// stability (stage 7)"): e_n of the three stress models (closed form and reference integral),
// the data of the paper's Fig. 9, and the soft-finger stability index of a set of contacts.
// Output is JSON. Exit status: 0 done, 2 bad command line (one line on stderr says why).
#include "contact/contact.hpp"
#include "contact/stability.hpp"
#include "json.hpp"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

using namespace quadgrasp;
using tools::Json;

namespace {

const char* kUsage =
    "usage: quadgrasp_contact COMMAND [options]\n"
    "commands:\n"
    "  en --model paraboloid|cylinder|hyperbolic --a A --b B [--pmin-ratio R]\n"
    "      e_n (eqs. 6-8) of a stress model with semi-axes A, B (any unit of length): the\n"
    "      closed form (eq. 10 / exact / eq. 12; none for the hyperbolic paraboloid) and the\n"
    "      reference integral. R = p_min/p_max of the hyperbolic paraboloid (< 1; default 0.5,\n"
    "      negative = CC2).\n"
    "  fig9 --json PATH|-\n"
    "      the data of Fig. 9: (a) e_n against b for a = 0.01 m, three models; (b) the exact\n"
    "      value, eq. (10) and Ciocarlie's 8/15 sqrt(ab) for ab = 1.\n"
    "  index --mu M --rho R --com X Y Z --contact PX PY PZ NX NY NZ EN [--contact ...]\n"
    "      the stability index Q (m) of soft contacts (point, inward unit normal, e_n in m).\n";

class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

double parse_number(const std::string& flag, const std::string& v) {
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !std::isfinite(d))
    throw UsageError(flag + " wants a number, got '" + v + "'");
  return d;
}

std::string num(double x) {
  std::ostringstream s;
  s << x;
  return s.str();
}

struct Args {
  std::vector<std::string> a;
  std::size_t i = 0;
  bool done() const { return i >= a.size(); }
  std::string next_value(const std::string& flag) {
    if (i >= a.size()) throw UsageError(flag + " needs a value");
    return a[i++];
  }
  std::vector<double> numbers(const std::string& flag, int count) {
    std::vector<double> v;
    for (int k = 0; k < count; ++k) {
      if (i >= a.size())
        throw UsageError(flag + " needs " + std::to_string(count) + " numbers, got " +
                         std::to_string(k));
      v.push_back(parse_number(flag, a[i++]));
    }
    return v;
  }
};

Json vec(const Eigen::VectorXd& v) {
  Json::Array out;
  for (int i = 0; i < v.size(); ++i) out.push_back(v(i));
  return Json(out);
}

Json field_json(const QuadraticFieldResult& r) {
  Json o = Json::object();
  o.set("e_n", r.e_n);
  o.set("area", r.area);
  o.set("force", r.force);
  o.set("regions", r.regions);
  Json areas = Json::array();
  for (double x : r.region_areas) areas.push(x);
  o.set("region_areas", areas);
  return o;
}

// The three models in normalised form (p_max = 1) over |x| <= a, |y| <= b (the pressure
// vanishes at |x| = a on the ends y = +-b in every model, so this rectangle is the contact's
// bounding box and clips nothing the model does not clip).
QuadraticFieldResult reference(const std::string& model, double a, double b, double ratio) {
  if (model == "paraboloid") return integrate_quadratic_field(1.0, -1 / (a * a), -1 / (b * b), a, b);
  if (model == "cylinder") return integrate_quadratic_field(1.0, -1 / (a * a), 0.0, a, b);
  return integrate_quadratic_field(ratio, -1 / (a * a), (1 - ratio) / (b * b), a, b);
}

int cmd_en(Args& args) {
  std::string model;
  double a = NAN, b = NAN, ratio = 0.5;
  bool have_ratio = false;
  while (!args.done()) {
    const std::string f = args.a[args.i++];
    if (f == "--model") model = args.next_value(f);
    else if (f == "--a") a = parse_number(f, args.next_value(f));
    else if (f == "--b") b = parse_number(f, args.next_value(f));
    else if (f == "--pmin-ratio") {
      ratio = parse_number(f, args.next_value(f));
      have_ratio = true;
    } else throw UsageError("en: unknown option '" + f + "'");
  }
  if (model.empty()) throw UsageError("en: --model is required");
  if (model != "paraboloid" && model != "cylinder" && model != "hyperbolic")
    throw UsageError("en: --model must be paraboloid, cylinder or hyperbolic, got '" + model + "'");
  if (std::isnan(a)) throw UsageError("en: --a is required");
  if (std::isnan(b)) throw UsageError("en: --b is required");
  if (!(a > 0)) throw UsageError("en: --a must be positive, got " + num(a));
  if (!(b > 0)) throw UsageError("en: --b must be positive, got " + num(b));
  if (have_ratio && model != "hyperbolic")
    throw UsageError("en: --pmin-ratio applies only to --model hyperbolic");
  if (!(ratio < 1))
    throw UsageError("en: --pmin-ratio must be < 1 (p_min / p_max), got " + num(ratio));

  Json o = Json::object();
  o.set("model", model);
  o.set("a", a);
  o.set("b", b);
  if (model == "paraboloid") {
    o.set("closed_form", en_closed_form_paraboloid(a, b));
    o.set("exact", en_exact_paraboloid(a, b));
    o.set("ciocarlie", en_ciocarlie(a, b));
  } else if (model == "cylinder") {
    o.set("closed_form", en_closed_form_parabolic_cylinder(a, b));
  } else {
    o.set("pmin_ratio", ratio);
    o.set("contact_condition", ratio > 0 ? "CC1" : "CC2");
    o.set("closed_form", nullptr);
  }
  o.set("reference", field_json(reference(model, a, b, ratio)));
  std::cout << o.dump() << "\n";
  return 0;
}

int cmd_fig9(Args& args) {
  std::string path;
  while (!args.done()) {
    const std::string f = args.a[args.i++];
    if (f == "--json") path = args.next_value(f);
    else throw UsageError("fig9: unknown option '" + f + "'");
  }
  if (path.empty()) throw UsageError("fig9: --json PATH|- is required");
  const double a = 0.01, ratio = 0.5;
  Json::Array bs, par_exact, par_eq10, par_ref, cyl_eq12, cyl_ref, hyp_ref;
  for (int i = 0; i <= 58; ++i) {
    const double b = 0.001 + 0.0005 * i;
    bs.push_back(b);
    par_exact.push_back(en_exact_paraboloid(a, b));
    par_eq10.push_back(en_closed_form_paraboloid(a, b));
    par_ref.push_back(reference("paraboloid", a, b, ratio).e_n);
    cyl_eq12.push_back(en_closed_form_parabolic_cylinder(a, b));
    cyl_ref.push_back(reference("cylinder", a, b, ratio).e_n);
    hyp_ref.push_back(reference("hyperbolic", a, b, ratio).e_n);
  }
  Json fa = Json::object();
  fa.set("a", a);
  fa.set("pmin_ratio", ratio);
  fa.set("b", Json(bs));
  fa.set("paraboloid_exact", Json(par_exact));
  fa.set("paraboloid_eq10", Json(par_eq10));
  fa.set("paraboloid_reference", Json(par_ref));
  fa.set("cylinder_eq12", Json(cyl_eq12));
  fa.set("cylinder_reference", Json(cyl_ref));
  fa.set("hyperbolic_reference", Json(hyp_ref));
  Json fb = Json::array();
  for (double r : {1.0, std::sqrt(2.0), 2.0, std::sqrt(8.0)}) {
    Json e = Json::object();
    e.set("a", r);
    e.set("b", 1 / r);
    e.set("exact", en_exact_paraboloid(r, 1 / r));
    e.set("eq10", en_closed_form_paraboloid(r, 1 / r));
    e.set("reference", reference("paraboloid", r, 1 / r, ratio).e_n);
    e.set("ciocarlie", en_ciocarlie(r, 1 / r));
    fb.push(e);
  }
  Json o = Json::object();
  o.set("units", "m (fig9a); dimensionless, a b = 1 (fig9b)");
  o.set("fig9a", fa);
  o.set("fig9b", fb);
  if (path == "-") {
    std::cout << o.dump() << "\n";
  } else {
    std::ofstream f(path);
    if (!f) throw UsageError("fig9: cannot write '" + path + "'");
    f << o.dump() << "\n";
  }
  return 0;
}

int cmd_index(Args& args) {
  double mu = NAN, rho = NAN;
  Eigen::Vector3d com(NAN, NAN, NAN);
  bool have_com = false;
  std::vector<SoftContact> contacts;
  while (!args.done()) {
    const std::string f = args.a[args.i++];
    if (f == "--mu") mu = parse_number(f, args.next_value(f));
    else if (f == "--rho") rho = parse_number(f, args.next_value(f));
    else if (f == "--com") {
      const auto v = args.numbers(f, 3);
      com = Eigen::Vector3d(v[0], v[1], v[2]);
      have_com = true;
    } else if (f == "--contact") {
      const auto v = args.numbers(f, 7);
      SoftContact c;
      c.point = Eigen::Vector3d(v[0], v[1], v[2]);
      c.normal = Eigen::Vector3d(v[3], v[4], v[5]);
      c.e_n = v[6];
      contacts.push_back(c);
    } else throw UsageError("index: unknown option '" + f + "'");
  }
  if (std::isnan(mu)) throw UsageError("index: --mu is required");
  if (std::isnan(rho)) throw UsageError("index: --rho is required");
  if (!have_com) throw UsageError("index: --com X Y Z is required");
  if (contacts.empty()) throw UsageError("index: at least one --contact is required");
  StabilityResult r;
  try {
    r = stability_index(contacts, com, rho, mu);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("index: ") + e.what());
  }
  Json o = Json::object();
  o.set("Q", r.q);
  o.set("force_closure", r.force_closure);
  o.set("mu_sum_e_n", r.mu_sum_e_n);
  o.set("direction", vec(r.direction));
  o.set("local_searches", r.local_searches);
  std::cout << o.dump() << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  for (int i = 1; i < argc; ++i) args.a.emplace_back(argv[i]);
  try {
    if (args.done()) throw UsageError("a command is required: en, fig9 or index");
    const std::string cmd = args.a[args.i++];
    if (cmd == "-h" || cmd == "--help") {
      std::cout << kUsage;
      return 0;
    }
    if (cmd == "en") return cmd_en(args);
    if (cmd == "fig9") return cmd_fig9(args);
    if (cmd == "index") return cmd_index(args);
    throw UsageError("unknown command '" + cmd + "' (en, fig9 or index)");
  } catch (const UsageError& e) {
    std::cerr << "quadgrasp_contact: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "quadgrasp_contact: " << e.what() << "\n";
    return 2;
  }
}
