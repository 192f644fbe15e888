// Input checks shared by the contact stage (internal; not part of the public API). Each throws
// std::invalid_argument with a message naming the field, what is allowed and the value given.
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace quadgrasp {
struct PadSpec;
struct ContactOptions;
}  // namespace quadgrasp

namespace quadgrasp::contact_detail {

inline std::string fmt(double x) {
  std::ostringstream s;
  s.precision(6);
  s << x;
  return s.str();
}

inline std::string fmt(const Eigen::Vector3d& v) {
  return "(" + fmt(v.x()) + ", " + fmt(v.y()) + ", " + fmt(v.z()) + ")";
}

inline void require_positive(const std::string& name, double x) {
  if (!(x > 0.0) || !std::isfinite(x))
    throw std::invalid_argument(name + " must be > 0 and finite, got " + fmt(x));
}

inline void require_non_negative(const std::string& name, double x) {
  if (!(x >= 0.0) || !std::isfinite(x))
    throw std::invalid_argument(name + " must be >= 0 and finite, got " + fmt(x));
}

inline void require_finite(const std::string& name, double x) {
  if (!std::isfinite(x)) throw std::invalid_argument(name + " must be finite, got " + fmt(x));
}

inline void require_finite(const std::string& name, const Eigen::Vector3d& v) {
  if (!v.allFinite()) throw std::invalid_argument(name + " must be finite, got " + fmt(v));
}

/// A unit vector to 1e-6 (NaN fails).
inline void require_unit(const std::string& name, const Eigen::Vector3d& v) {
  const double norm = v.norm();
  if (!(std::abs(norm - 1.0) <= 1e-6))
    throw std::invalid_argument(name + " must be a unit vector, got " + fmt(v) + " (norm " +
                                fmt(norm) + ")");
}

/// PadSpec sizes > 0 and ContactOptions in range (contact.cpp).
void validate_pad_and_options(const PadSpec& pad, const ContactOptions& options);

}  // namespace quadgrasp::contact_detail
