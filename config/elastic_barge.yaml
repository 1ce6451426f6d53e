# The hyper-elastic barge of issue 6: the crane barge's box hull, mass and G, no payload,
# its structure a free-free Euler-Bernoulli beam along x.
# SI units; origin at the calm waterline, midship, centreline; x forward, y to port, z up.
name: elastic_barge
environment:
  rho: 1025.0
  g: 9.81
  water_depth: .inf
hull:
  type: box
  length: 100.0
  beam: 30.0
  draft: 6.0
mass:
  total_mass: 18450000.0            # [kg] = rho x displaced volume, as the crane barge
  centre_of_gravity: [0.0, 0.0, 1.0]
  # Uniform mass per length (m' = 184,500 kg/m) forces k_yy^2 = L^2/12 + r_z^2 and
  # k_zz^2 = L^2/12 + r_y^2 (r_y, r_z: the section's radii of gyration about the beam axis):
  # the crane barge's 28 and 29 m are impossible (L/sqrt(12) = 28.87 m).  We keep its roll
  # radius k_xx = 11 m and its k_zz^2 - k_yy^2 = 57 m^2: r_y^2 = 89, r_z^2 = 32 m^2
  # (r_y = 9.43, r_z = 5.66 m), so k = (11, sqrt(865.33), sqrt(922.33)).
  radii_of_gyration: [11.0, 29.416549, 30.369941]
structure:
  type: free_free_beam   # axis through G (y = 0, z = 1); uniform mass per length = total_mass / length
  # Chosen so that the 2-node vertical, 2-node horizontal bending and first torsion modes fall
  # in 0.8-2.5 rad/s in water, apart from each other and from the rigid resonances (~0.6-0.9).
  # One-mode estimates, omega^2 = (K + C) / (M + A), unit bow amplitude
  # (bending: M = m' L/4, K = EI beta^4 L/4, beta_1 = 4.730/L; C_hs = rho g B L/4 vertically;
  # torsion: M = m' (r_y^2 + r_z^2) L/2, K = GJ (pi/L)^2 L/2, C_hs + C_g = (rho g (B^3/12 - B T^2/2)
  # - m' g z_G) L/2 = 1.54e7 L/2 N m), with strip-theory added masses, to be checked by BEM:
  #   vertical:   a' ~ 1.5 m' (2-D heave of a B/T = 5 section, 3-D and mode-shape reduced)
  #     EI_v = 1.0e11: in vacuo 1.65 rad/s (Euler-Bernoulli), 1.53 with the section's rotary
  #     inertia (which eq. (6) includes); in water ~sqrt((5.0e5 + 3.0e5) / 4.6e5) = 1.3 rad/s
  #   horizontal: a' ~ 0.4 m' (2-D sway of a 6 m deep section)
  #     EI_h = 2.2e11 (about 2 x EI_v: the barge is 5 times wider than deep; 3.0e11 put the mode at
  #     2.32 rad/s in water, too near the top of the band): in vacuo 2.44 (EB), 2.04 rad/s with
  #     rotary inertia (r_y = 9.4 m is large for a 100 m beam); in water ~1.9 rad/s
  #   torsion:    roll added inertia ~ 0.2 of the section's polar inertia m' 121 m^2
  #     GJ = 3.0e10: in vacuo 1.15 rad/s, in water ~sqrt((3.0e7 + 1.54e7) / 2.68e7) = 1.3 rad/s
  # Checked with Capytaine (2.5 m panels, A(omega) at 0.4-2.6 rad/s, natural_modes, coupled):
  #   torsion_1 1.169, vertical_bending_1 1.354, horizontal_bending_1 1.997 rad/s in water
  #   (5 m panels: 1.165, 1.350, 2.318 with EI_h = 3e11); the 3-node modes lie higher:
  #   vertical_bending_2 3.01, horizontal_bending_2 4.68 rad/s.  The BEM added masses are
  #   larger than the estimates for torsion (A/M ~ 0.48) and smaller for vertical bending
  #   (A/M ~ 1.05 of the generalized mass, which includes the rotary inertia).
  ei_vertical: 1.0e11     # [N m^2], bending about y
  ei_horizontal: 2.2e11   # [N m^2], bending about z
  gj: 3.0e10              # [N m^2]
  n_modes: {vertical: 2, horizontal: 2, torsion: 1}
bem:
  panel_size: 2.5
  lid_depth: 0.3
  lid_inset: 1.25
  # 0.02 rad/s as the crane barge: the excitation's impulse response is built from these points, and in
  # oblique seas the phase of F turns by 2 omega x / g per rad/s (0.4 rad per 0.02 step at the ends of
  # the hull at 2 rad/s); at 0.05 the time-domain motions missed the frequency domain by up to 7.5 %
  omega_min: 0.02
  omega_max: 3.0
  omega_step: 0.02
  headings_deg: {start: 0.0, stop: 330.0, step: 30.0}
