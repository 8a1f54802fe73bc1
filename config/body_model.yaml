# Body model for transient contact (power and force limiting), one entry per body region.
#
# SOURCE: ISO/TS 15066:2016 "Robots and robotic devices - Collaborative robots", Annex A
#   (Table A.2: maximum permissible quasi-static force F_s and effective spring constant k per
#   body region; Table A.3: effective mass m_H of the body region), as reproduced in
#   arXiv 2311.13814, Table 1. Regions and numbers as in docs/contact-safety.md ("The body model").
# TRANSIENT FACTOR c_T: the transient force limit is F_T = c_T * F_s. Annex A allows twice the
#   quasi-static value for transient contact (c_T = 2); we take c_T = 1 for skull/forehead and
#   face (no transient allowance: contact with the head is to be avoided), as docs/contact-safety.md says.
#
# Fields (all required, all > 0; nothing else is accepted):
#   name              region name (unique; the index of an entry in this list is the
#                     `body_region` value published on /posture_controller/contact)
#   max_force         F_s [N], maximum permissible quasi-static contact force
#   transient_factor  c_T [1], transient force limit F_T = c_T * F_s
#   stiffness         k [N/mm] as in the standard's table (the code converts to N/m)
#   mass              m_H [kg], effective mass of the body region
#
# To use other limits (e.g. ISO 10218-2:2025 or a site's risk assessment), copy this file,
# edit it and pass it as the posture_controller parameter `body_model_file` (or load it with
# core.body_model.load_body_model(path)).
source: ISO/TS 15066:2016 Annex A (Tables A.2, A.3) as reproduced in arXiv 2311.13814 Table 1
regions:
  - {name: skull_forehead,    max_force: 130, transient_factor: 1, stiffness: 150, mass: 4.4}
  - {name: face,              max_force: 65,  transient_factor: 1, stiffness: 75,  mass: 4.4}
  - {name: neck,              max_force: 150, transient_factor: 2, stiffness: 50,  mass: 1.2}
  - {name: back_shoulders,    max_force: 210, transient_factor: 2, stiffness: 35,  mass: 40}
  - {name: chest,             max_force: 140, transient_factor: 2, stiffness: 25,  mass: 40}
  - {name: abdomen,           max_force: 110, transient_factor: 2, stiffness: 10,  mass: 40}
  - {name: pelvis,            max_force: 180, transient_factor: 2, stiffness: 25,  mass: 40}
  - {name: upper_arms_elbows, max_force: 150, transient_factor: 2, stiffness: 30,  mass: 3}
  - {name: lower_arms_wrists, max_force: 160, transient_factor: 2, stiffness: 40,  mass: 2}
  - {name: hands_fingers,     max_force: 140, transient_factor: 2, stiffness: 75,  mass: 0.6}
  - {name: thighs_knees,      max_force: 220, transient_factor: 2, stiffness: 50,  mass: 75}
  - {name: lower_legs,        max_force: 130, transient_factor: 2, stiffness: 60,  mass: 75}
