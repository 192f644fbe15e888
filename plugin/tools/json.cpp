#include "json.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace quadgrasp::tools {

Json& Json::set(const std::string& key, Json value) {
  auto* o = std::get_if<std::shared_ptr<Object>>(&v_);
  if (!o) throw std::logic_error("Json::set on a non-object");
  for (auto& [k, v] : **o)
    if (k == key) {
      v = std::move(value);
      return *this;
    }
  (*o)->emplace_back(key, std::move(value));
  return *this;
}

Json& Json::merge(const Json& other) {
  const auto* o = std::get_if<std::shared_ptr<Object>>(&other.v_);
  if (!o) throw std::logic_error("Json::merge of a non-object");
  for (const auto& [k, v] : **o) set(k, v);
  return *this;
}

Json& Json::push(Json value) {
  auto* a = std::get_if<std::shared_ptr<Array>>(&v_);
  if (!a) throw std::logic_error("Json::push on a non-array");
  (*a)->push_back(std::move(value));
  return *this;
}

namespace {
void escape(std::string& out, const std::string& s) {
  out += '"';
  for (unsigned char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      case '\r': out += "\\r"; break;
      default:
        if (c < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out += static_cast<char>(c);
        }
    }
  }
  out += '"';
}
}  // namespace

void Json::dump_to(std::string& out, int indent, int depth) const {
  const std::string pad = indent > 0 ? "\n" + std::string((depth + 1) * indent, ' ') : "";
  const std::string end = indent > 0 ? "\n" + std::string(depth * indent, ' ') : "";
  if (std::holds_alternative<std::nullptr_t>(v_)) {
    out += "null";
  } else if (auto* b = std::get_if<bool>(&v_)) {
    out += *b ? "true" : "false";
  } else if (auto* d = std::get_if<double>(&v_)) {
    if (!std::isfinite(*d)) {
      out += "null";  // JSON has no inf/nan
    } else if (*d == std::floor(*d) && std::abs(*d) < 1e15) {
      out += std::to_string(static_cast<long long>(*d));
    } else {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.9g", *d);
      out += buf;
    }
  } else if (auto* s = std::get_if<std::string>(&v_)) {
    escape(out, *s);
  } else if (auto* a = std::get_if<std::shared_ptr<Array>>(&v_)) {
    out += '[';
    bool first = true;
    for (const auto& x : **a) {
      out += first ? "" : ",";
      out += pad;
      x.dump_to(out, indent, depth + 1);
      first = false;
    }
    if (!(*a)->empty()) out += end;
    out += ']';
  } else if (auto* o = std::get_if<std::shared_ptr<Object>>(&v_)) {
    out += '{';
    bool first = true;
    for (const auto& [k, x] : **o) {
      out += first ? "" : ",";
      out += pad;
      escape(out, k);
      out += indent > 0 ? ": " : ":";
      x.dump_to(out, indent, depth + 1);
      first = false;
    }
    if (!(*o)->empty()) out += end;
    out += '}';
  }
}

std::string Json::dump(int indent) const {
  std::string out;
  dump_to(out, indent, 0);
  return out + (indent > 0 ? "\n" : "");
}

}  // namespace quadgrasp::tools
