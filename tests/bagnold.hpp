// The incline's references, shared by the validation of the granular model
// (test_validation_granular.cpp) and the grid's Bagnold check (test_grid_fields.cpp): the glass
// beads of cases/incline_bagnold.toml, the steady Bagnold profile and the continuum model's
// start-up from rest.
#pragma once
#include <algorithm>
#include <cmath>
#include <vector>

namespace granmps::testing {

// The glass beads of the shipped incline case (cases/incline_bagnold.toml, docs/method.md,
// Rheology).
struct GlassBeads {
  static constexpr double mu_s = 0.38186, mu_2 = 0.64347, I0 = 0.279, eta_max = 1.0e4;  // Pa s
  static constexpr double d = 0.5e-3, rho_s = 2500.0, phi = 0.6, g = 9.81;  // m, kg/m^3, -, m/s^2
};

// Steady Bagnold velocity at height z in a layer of depth h at incline angle theta (rad),
// docs/method.md, Validation cases, with phi_0 = rho_b / rho_s.
inline double bagnold_velocity(double theta, double h, double z) {
  using G = GlassBeads;
  const double I_theta = G::I0 * (std::tan(theta) - G::mu_s) / (G::mu_2 - std::tan(theta));
  return 2.0 / 3.0 * I_theta / G::d * std::sqrt(G::phi * G::g * std::cos(theta)) *
         (std::pow(h, 1.5) - std::pow(std::max(h - z, 0.0), 1.5));
}

// The start-up from rest of the mu(I) layer on the incline, solved as the continuum model itself:
// rho du/dt = rho g sin(theta) + d tau/dz, tau = eta du/dz, eta = min(mu(I) p / |du/dz|, eta_max),
// I = |du/dz| d sqrt(rho_s / p), p = rho g cos(theta) (h - z), u = 0 on the base, tau = 0 at the
// surface. Implicit finite differences on 120 cells with the viscosity lagged one step of 1 ms
// (30 cells agree to 0.1% at 6 s). Returns u(z_probe) at each of the (ascending) times.
inline std::vector<double> mu_i_layer_startup(double theta, double h, double z_probe,
                                              const std::vector<double>& times) {
  using G = GlassBeads;
  const double rho_s = G::rho_s, rho = G::rho_s * G::phi, g = G::g, d = G::d;
  const double mu_s = G::mu_s, mu_2 = G::mu_2, I0 = G::I0, eta_max = G::eta_max;
  const int cells = 120;
  const double dz = h / cells, dt = 1.0e-3;
  std::vector<double> u(cells, 0.0), eta(cells + 1), a(cells), b(cells), c(cells), r(cells);
  std::vector<double> out;
  double t = 0.0;
  for (double t_out : times) {
    while (t < t_out - 0.5 * dt) {
      // Face k sits at z = k dz; face 0 is the base (u = 0 there, half a cell from u[0]).
      for (int k = 0; k <= cells; ++k) {
        if (k == cells) {
          eta[k] = 0.0;
          continue;
        }
        const double rate = std::abs(k == 0 ? u[0] / (0.5 * dz) : (u[k] - u[k - 1]) / dz);
        const double p = rho * g * std::cos(theta) * (h - k * dz);
        if (rate == 0.0) {
          eta[k] = eta_max;
          continue;
        }
        const double I = rate * d / std::sqrt(p / rho_s);
        eta[k] = std::min((mu_s + (mu_2 - mu_s) * I / (I0 + I)) * p / rate, eta_max);
      }
      for (int k = 0; k < cells; ++k) {
        const double below = eta[k] / (dz * dz) * (k == 0 ? 2.0 : 1.0);
        const double above = eta[k + 1] / (dz * dz);
        a[k] = k > 0 ? -below : 0.0;
        b[k] = rho / dt + below + above;
        c[k] = -above;
        r[k] = rho / dt * u[k] + rho * g * std::sin(theta);
      }
      for (int k = 1; k < cells; ++k) {  // Thomas algorithm
        const double m = a[k] / b[k - 1];
        b[k] -= m * c[k - 1];
        r[k] -= m * r[k - 1];
      }
      u[cells - 1] = r[cells - 1] / b[cells - 1];
      for (int k = cells - 2; k >= 0; --k) u[k] = (r[k] - c[k] * u[k + 1]) / b[k];
      t += dt;
    }
    const double s = std::clamp(z_probe / dz - 0.5, 0.0, cells - 1.0);
    const int k = std::min(static_cast<int>(s), cells - 2);
    out.push_back(u[k] + (s - k) * (u[k + 1] - u[k]));
  }
  return out;
}

}  // namespace granmps::testing
