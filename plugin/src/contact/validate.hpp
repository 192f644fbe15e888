// Input checks shared by the contact stage (internal; not part of the public API). Each throws
// std::invalid_argument with a message naming the field, what is allowed and the value given.
// Names are string_views so that a check that passes builds no string (the grid path runs
// these on every call, tens of thousands of times per plan).
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>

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

inline void require_positive(std::string_view name, double x) {
  if (!(x > 0.0) || !std::isfinite(x))
    throw std::invalid_argument(std::string(name) + " must be > 0 and finite, got " + fmt(x));
}

inline void require_non_negative(std::string_view name, double x) {
  if (!(x >= 0.0) || !std::isfinite(x))
    throw std::invalid_argument(std::string(name) + " must be >= 0 and finite, got " + fmt(x));
}

inline void require_finite(std::string_view name, double x) {
  if (!std::isfinite(x))
    throw std::invalid_argument(std::string(name) + " must be finite, got " + fmt(x));
}

inline void require_finite(std::string_view name, const Eigen::Vector3d& v) {
  if (!v.allFinite())
    throw std::invalid_argument(std::string(name) + " must be finite, got " + fmt(v));
}

/// A unit vector to 1e-6 (NaN fails).
inline void require_unit(std::string_view name, const Eigen::Vector3d& v) {
  const double norm = v.norm();
  if (!(std::abs(norm - 1.0) <= 1e-6))
    throw std::invalid_argument(std::string(name) + " must be a unit vector, got " + fmt(v) +
                                " (norm " + fmt(norm) + ")");
}

/// PadSpec sizes > 0 and ContactOptions in range (contact.cpp).
void validate_pad_and_options(const PadSpec& pad, const ContactOptions& options);

}  // namespace quadgrasp::contact_detail
