// Strict reading of the project's JSON model files (models/gripper.json, sim/config/physics.json):
// every key must be known, every value of its type; a problem is thrown as the caller's error
// type with the message "<file>: <key> <what is wrong>", e.g. "gripper.json: pad.width_m must be
// a number, got string". Header-only (nlohmann::json and Eigen), private to the project.
#pragma once

#include <nlohmann/json.hpp>

#include <Eigen/Core>

#include <cmath>
#include <fstream>
#include <initializer_list>
#include <set>
#include <string>
#include <utility>

namespace quadgrasp::strict_json {

using nlohmann::json;

template <class Error>
class Reader {
 public:
  /// `source`: the file's path (the messages' first word). `always`: keys allowed in every
  /// object besides those each call lists (documentation such as "note" and "sources").
  explicit Reader(std::string source, std::initializer_list<const char*> always = {})
      : source_(std::move(source)), always_(always.begin(), always.end()) {}

  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw Error(source_ + ": " + key + " " + what);
  }

  /// The file parsed; its top level must be an object with only `allowed` keys. `what` names
  /// the file in "cannot open the <what>".
  json parse_file(const std::string& what, std::initializer_list<const char*> allowed) const {
    std::ifstream in(source_);
    if (!in) throw Error(source_ + ": cannot open the " + what);
    json root;
    try {
      root = json::parse(in);
    } catch (const json::exception& e) {  // parse_error, or out_of_range on overflow (1e999)
      throw Error(source_ + ": not valid JSON (" + e.what() + "); note that NaN and Infinity are not JSON numbers");
    }
    if (!root.is_object()) fail("(top level)", "must be a JSON object");
    check_keys(root, "", allowed);
    return root;
  }

  /// The same for a text (a description that came in a message).
  json parse_text(const std::string& text, std::initializer_list<const char*> allowed) const {
    json root;
    try {
      root = json::parse(text);
    } catch (const json::exception& e) {
      throw Error(source_ + ": not valid JSON (" + e.what() + "); note that NaN and Infinity are not JSON numbers");
    }
    if (!root.is_object()) fail("(top level)", "must be a JSON object");
    check_keys(root, "", allowed);
    return root;
  }

  void check_keys(const json& obj, const std::string& prefix, std::initializer_list<const char*> allowed) const {
    std::set<std::string> ok(allowed.begin(), allowed.end());
    ok.insert(always_.begin(), always_.end());
    for (auto it = obj.begin(); it != obj.end(); ++it) {
      if (ok.count(it.key()) == 0) {
        std::string list;
        for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
        fail(prefix + it.key(), "is not a known key (expected one of: " + list + ")");
      }
    }
  }

  /// root[key], an object with only `allowed` keys (its keys are named "key.<name>").
  const json& section(const json& root, const std::string& key, std::initializer_list<const char*> allowed) const {
    if (!root.contains(key)) fail(key, "is missing (expected an object)");
    const json& s = root.at(key);
    if (!s.is_object()) fail(key, "must be an object, got " + std::string(s.type_name()));
    check_keys(s, key + ".", allowed);
    return s;
  }

  double number(const json& obj, const std::string& prefix, const std::string& key) const {
    if (!obj.contains(key)) fail(prefix + key, "is missing (expected a number)");
    return number_value(obj.at(key), prefix + key);
  }

  int integer(const json& obj, const std::string& prefix, const std::string& key) const {
    if (!obj.contains(key)) fail(prefix + key, "is missing (expected an integer)");
    const json& v = obj.at(key);
    if (!v.is_number_integer()) fail(prefix + key, "must be an integer, got " + v.dump());
    return v.get<int>();
  }

  template <int N>
  Eigen::Matrix<double, N, 1> vec(const json& obj, const std::string& prefix, const std::string& key) const {
    if (!obj.contains(key)) fail(prefix + key, "is missing (expected " + std::to_string(N) + " numbers)");
    const json& v = obj.at(key);
    if (!v.is_array() || v.size() != N)
      fail(prefix + key, "must be an array of " + std::to_string(N) + " numbers, got " + v.dump());
    Eigen::Matrix<double, N, 1> out;
    for (int i = 0; i < N; ++i) out[i] = number_value(v[i], prefix + key + "[" + std::to_string(i) + "]");
    return out;
  }

  std::string text(const json& obj, const std::string& prefix, const std::string& key) const {
    if (!obj.contains(key)) fail(prefix + key, "is missing (expected a string)");
    return text_value(obj.at(key), prefix + key);
  }

  std::string text_or(const json& obj, const std::string& prefix, const std::string& key,
                      const std::string& fallback) const {
    return obj.contains(key) ? text_value(obj.at(key), prefix + key) : fallback;
  }

 private:
  double number_value(const json& v, const std::string& name) const {
    if (!v.is_number()) fail(name, "must be a number, got " + std::string(v.type_name()));
    const double d = v.get<double>();
    if (!std::isfinite(d)) fail(name, "must be finite");  // (a parsed file cannot hold one)
    return d;
  }

  std::string text_value(const json& v, const std::string& name) const {
    if (!v.is_string()) fail(name, "must be a string, got " + std::string(v.type_name()));
    return v.get<std::string>();
  }

  std::string source_;
  std::set<std::string> always_;
};

}  // namespace quadgrasp::strict_json
