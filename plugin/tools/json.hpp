// A minimal JSON writer for the tools' machine-readable output (no parsing needed here).
#pragma once

#include <map>
#include <memory>
#include <string>
#include <variant>
#include <vector>

namespace quadgrasp::tools {

class Json {
 public:
  using Object = std::vector<std::pair<std::string, Json>>;  // keeps insertion order
  using Array = std::vector<Json>;
  Json() : v_(nullptr) {}
  Json(std::nullptr_t) : v_(nullptr) {}
  Json(bool b) : v_(b) {}
  Json(int i) : v_(static_cast<double>(i)) {}
  Json(long i) : v_(static_cast<double>(i)) {}
  Json(unsigned long i) : v_(static_cast<double>(i)) {}
  Json(long long i) : v_(static_cast<double>(i)) {}
  Json(double d) : v_(d) {}
  Json(const char* s) : v_(std::string(s)) {}
  Json(std::string s) : v_(std::move(s)) {}
  Json(Array a) : v_(std::make_shared<Array>(std::move(a))) {}
  Json(Object o) : v_(std::make_shared<Object>(std::move(o))) {}
  static Json object() { return Json(Object{}); }
  static Json array() { return Json(Array{}); }
  /// Object: set (or replace) a key. Array: not allowed.
  Json& set(const std::string& key, Json value);
  /// Object: set every key of another object.
  Json& merge(const Json& other);
  /// Array: append.
  Json& push(Json value);
  std::string dump(int indent = 2) const;

 private:
  void dump_to(std::string& out, int indent, int depth) const;
  std::variant<std::nullptr_t, bool, double, std::string, std::shared_ptr<Array>,
               std::shared_ptr<Object>>
      v_;
};

}  // namespace quadgrasp::tools
