# Reference case: a box crane barge with a payload hanging from its crane.
# SI units; origin at the calm waterline, midship, centreline; x forward, y to port, z up.
name: crane_barge
environment:
  rho: 1025.0          # sea water density [kg/m^3]
  g: 9.81              # [m/s^2]
  water_depth: .inf    # deep water
hull:
  type: box
  length: 100.0        # along x [m]
  beam: 30.0           # along y [m]
  draft: 6.0           # [m]
mass:                  # the whole system, payload included and fixed at its hanging position
  total_mass: 18450000.0            # [kg] = rho x displaced volume
  centre_of_gravity: [0.0, 0.0, 1.0]
  radii_of_gyration: [11.0, 28.0, 29.0]   # kxx, kyy, kzz about G [m]; no products of inertia
payload:
  mass: 400000.0       # point mass [kg]
  wire_length: 25.0    # [m]
  crane_tip: [30.0, 12.0, 45.0]           # the payload hangs at (30, 12, 20)
bem:
  panel_size: 1.25     # hull panel edge [m]; 2.8e3 hull panels
  lid_depth: 0.3       # the irregular-frequency lid lies this far below the waterline [m]:
                       # at 0.1 m it left a spurious negative-damping spike near 2.65 rad/s
                       # (1.25 m panels); at 0.3 and 0.5 m B(w) is smooth and the two agree
  lid_inset: 0.625     # and this far inside the hull walls [m] (half a panel)
  omega_min: 0.02      # [rad/s]
  omega_max: 3.0
  omega_step: 0.02
  headings_deg: {start: 0.0, stop: 345.0, step: 15.0}
