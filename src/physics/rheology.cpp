#include "physics/rheology.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace granmps {

double plastic_viscosity(double yield, double shear_rate, Regularisation regularisation,
                         double eta_max, double smooth_rate) {
  if (regularisation == Regularisation::cap) {
    if (yield <= 0.0) return 0.0;
    return shear_rate > 0.0 ? std::min(yield / shear_rate, eta_max) : eta_max;
  }
  return std::min(yield / std::sqrt(shear_rate * shear_rate + smooth_rate * smooth_rate), eta_max);
}

double MuI::inertial_number(double shear_rate, double pressure) const {
  if (shear_rate <= 0.0) return 0.0;
  if (pressure <= 0.0) return std::numeric_limits<double>::infinity();
  return shear_rate * p_.grain_diameter * std::sqrt(p_.grain_density / pressure);
}

RheologyState MuI::evaluate(double shear_rate, double pressure) const {
  RheologyState s;
  pressure = std::max(pressure, 0.0);
  s.I = inertial_number(shear_rate, pressure);
  s.mu = std::isinf(s.I) ? p_.mu_2 : friction(s.I);
  s.phi = std::isinf(s.I) ? 0.0 : std::max(0.0, p_.phi_max - p_.delta_phi * s.I);
  s.eta =
      plastic_viscosity(s.mu * pressure, shear_rate, p_.regularisation, p_.eta_max, p_.smooth_rate);
  if (std::isinf(s.I)) s.I = 0.0;  // no pressure: report I = 0 rather than infinity in output
  return s;
}

}  // namespace granmps
