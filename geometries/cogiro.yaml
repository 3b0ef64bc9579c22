# CoGiRo (LIRMM / Tecnalia), 8 cables, suspended (all anchors at the top of the frame).
#
# Numbers: copied verbatim (no rounding) from cdprkit shared/robots/cogiro_caspr.yaml, cable set 'original'
#   (original source: darwinlau/CASPR @ a6971eeb65c4167ac856d147fc37443b07d0010d,
#   data/model_config/models/SCDM/spatial_manipulators/CoGiRo/CoGiRo_cables.xml). These are the laser-tracker
#   values of Table I (November 2015 measurements) of CoGiRo_description.pdf, "Cable-Suspended Parallel Robot
#   CoGiRo", May 23, 2016, in the same CASPR folder (see shared/robots/cogiro_all_versions.yaml).
#   Numbering: cable_1..cable_8 follow the CASPR file ("cable 1".."cable 8") = Table I indices 0..7.
#   a_i = cable entry point of the swivelling pulley (fixed), b_i = hoist-ring centre; base frame on the ground
#   at the workspace centre, z up.
# Convention (cdprkit): R = Rx(a)*Ry(b)*Rz(c) (XYZ angles, degrees in the workspace block);
#   l_i = || a_i - r - R b_i ||, a_i = anchor (world frame), b_i = platform point (platform frame), metres.
#   The CASPR header states SPATIAL_EULER_XYZ, R = Rx(alpha)*Ry(beta)*Rz(gamma), i.e. the same convention.
#
# Workspace (no source gives bounds; CASPR q_min/q_max are only joint bounds): all anchors lie at z = 5.3874..5.42,
#   so their 3-D hull is a thin slab; "inside the hull" is taken as the vertical prism over the anchors' x-y hull
#   (x about +-7.1..7.5, y about +-5.1..5.5), between the ground and the anchor plane.
#   Box: x [-4, 4], y [-3, 3], z [0.5, 3.0], +-15 deg about each axis. Margins (sampled poses): every platform
#   point >= 1.66 m inside the x-y hull, >= 0.25 m above the ground, >= 1.23 m below the lowest anchor
#   (the platform is about 1 m tall, b_z 0..1).
name: cogiro
description: "CoGiRo (LIRMM/Tecnalia) suspended CDPR, 8 cables, laser-tracker geometry (Nov 2015)"
source: "darwinlau/CASPR @ a6971eeb65c4167ac856d147fc37443b07d0010d, data/model_config/models/SCDM/spatial_manipulators/CoGiRo/CoGiRo_cables.xml, cable set original = Table I (November 2015) of CoGiRo_description.pdf, Cable-Suspended Parallel Robot CoGiRo, May 23, 2016 (via cdprkit shared/robots/cogiro_caspr.yaml)"
frame: world
cables:
  - name: cable_1
    anchor: [-7.1775, -5.4361, 5.3911]
    platform: [0.5032, -0.4928, 0.0]
  - name: cable_2
    anchor: [-7.4594, -5.1504, 5.3999]
    platform: [-0.5097, 0.3508, 0.9976]
  - name: cable_3
    anchor: [-7.3911, 5.1940, 5.3976]
    platform: [-0.5032, -0.2700, 0.0]
  - name: cable_4
    anchor: [-7.1026, 5.4753, 5.4094]
    platform: [0.4960, 0.3561, 0.9996]
  - name: cable_5
    anchor: [7.2398, 5.3759, 5.4093]
    platform: [-0.5032, 0.4928, 0.0]
  - name: cable_6
    anchor: [7.5208, 5.0851, 5.4200]
    platform: [0.4998, -0.3404, 0.9991]
  - name: cable_7
    anchor: [7.4461, -5.2539, 5.3874]
    platform: [0.5021, 0.2750, -0.0007]
  - name: cable_8
    anchor: [7.1608, -5.5342, 5.3973]
    platform: [-0.5045, -0.3463, 0.9976]
workspace:
  position_min: [-4.0, -3.0, 0.5]
  position_max: [4.0, 3.0, 3.0]
  rotation_min_deg: [-15.0, -15.0, -15.0]
  rotation_max_deg: [15.0, 15.0, 15.0]
