// Rheology laws behind one interface: the effective viscosity eta(|gamma|, p+) that the implicit
// viscous step uses, plus the diagnostics (I, mu, phi) that users read.
#pragma once
#include <memory>
#include <string>

namespace granmps {

struct RheologyState {
  double eta = 0.0;  // effective viscosity, Pa s
  double I = 0.0;    // inertial number (0 for a Newtonian fluid)
  double mu = 0.0;   // friction coefficient (0 for a Newtonian fluid)
  double phi = 0.0;  // volume fraction (diagnostic; 0 for a Newtonian fluid)
};

class Rheology {
 public:
  virtual ~Rheology() = default;
  // shear_rate = |gamma| = sqrt(0.5 gamma:gamma) in 1/s; pressure = p+ >= 0 in Pa.
  virtual RheologyState evaluate(double shear_rate, double pressure) const = 0;
  // Largest viscosity the law can return (sets the explicit viscous dt limit), Pa s.
  virtual double max_viscosity() const = 0;
  virtual std::string name() const = 0;
  // Whether eta depends on the flow (|gamma|, p+); a constant one needs no per-step update.
  virtual bool depends_on_flow() const { return true; }
};

class Newtonian final : public Rheology {
 public:
  explicit Newtonian(double viscosity) : eta_(viscosity) {}
  RheologyState evaluate(double, double) const override { return {eta_, 0.0, 0.0, 0.0}; }
  double max_viscosity() const override { return eta_; }
  std::string name() const override { return "newtonian"; }
  bool depends_on_flow() const override { return false; }

 private:
  double eta_;
};

enum class Regularisation { cap, smooth };

// The viscosity that carries a yield stress `yield` (Pa) at the shear rate |gamma| (1/s):
// min(yield/|gamma|, eta_max) (cap), or min(yield/sqrt(|gamma|^2 + lambda^2), eta_max) (smooth);
// zero without strength (docs/method.md, Rheology). Every yield-stress law regularises this way.
double plastic_viscosity(double yield, double shear_rate, Regularisation regularisation,
                         double eta_max, double smooth_rate);

struct MuIParameters {
  double grain_diameter = 0.0;  // m
  double grain_density = 0.0;   // kg/m^3 (enters I)
  double mu_s = 0.38186;        // tan(20.9 deg), Jop et al. 2006 glass beads
  double mu_2 = 0.64347;        // tan(32.76 deg)
  double I0 = 0.279;
  double eta_max = 1e4;  // Pa s: cap of the static core (Lagree et al. 2011)
  Regularisation regularisation = Regularisation::cap;
  double smooth_rate = 1e-3;  // 1/s: lambda of mu p / sqrt(|gamma|^2 + lambda^2)
  double phi_max = 0.6;
  double delta_phi = 0.2;
};

// mu(I) of Jop, Forterre & Pouliquen (2006): mu_s + (mu_2 - mu_s)/(I0/I + 1).
class MuI final : public Rheology {
 public:
  explicit MuI(const MuIParameters& p) : p_(p) {}
  double friction(double I) const { return p_.mu_s + (p_.mu_2 - p_.mu_s) * I / (p_.I0 + I); }
  double inertial_number(double shear_rate, double pressure) const;
  RheologyState evaluate(double shear_rate, double pressure) const override;
  double max_viscosity() const override { return p_.eta_max; }
  std::string name() const override { return "mu_i"; }
  const MuIParameters& parameters() const { return p_; }

 private:
  MuIParameters p_;
};

}  // namespace granmps
