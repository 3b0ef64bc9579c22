# CaRoCa (IRT Jules Verne / LS2N, Nantes), 8 cables, CASPR's 'original' cable set: all eight anchors (pulley
# exit points) at z = 3.221 m, in four pairs near the corners of a 3.3 x 6.3 m rectangle, so this model is
# suspended; a small 0.32 x 0.42 x 0.21 m platform.
#
# Numbers: copied verbatim from cdprkit shared/robots/caroca_caspr.yaml, cable set 'original' (original source:
#   darwinlau/CASPR @ a6971eeb65c4167ac856d147fc37443b07d0010d,
#   data/model_config/models/SCDM/spatial_manipulators/CAROCA/CAROCA_cables.xml, added 2017-06-22). CASPR has no
#   citation for it. Cable 7's anchor x = 1.359 where its mirror images have 1.350: probably a typo in the
#   source, kept verbatim (the numbers are the source's, not ours).
#   Numbering: cable_1..cable_8 = CASPR cables "1".."8".
# Convention (cdprkit): R = Rx(a)*Ry(b)*Rz(c) (XYZ angles); l_i = || a_i - r - R b_i ||, metres (CASPR's
#   SPATIAL_EULER_XYZ is the same).
#
# Workspace (no source gives one; CASPR's q_min/q_max are ±3.5 m, 0..3.5 m, ±180 deg): the anchors' x-y hull
#   is an octagon inside x ±1.66, y ±3.16 (its sides at x = ±1.66 for |y| <= 2.85 and y = ±3.16 for
#   |x| <= 1.35); the platform points lie within 0.27 m of its origin. Box: x [-1.0, 1.0], y [-2.2, 2.2],
#   z [0.5, 2.5], ±15 deg about each axis. Check (20,000 sampled poses and the box corners): every platform point
#   stays inside the prism over the anchors' hull, at least 0.31 m from its sides and the ground, and at least
#   0.53 m below the anchor plane.
name: caroca
description: "CaRoCa (IRT Jules Verne / LS2N), 8 cables, CASPR cable set 'original' (suspended: all anchors at 3.221 m)"
source: "darwinlau/CASPR @ a6971eeb65c4167ac856d147fc37443b07d0010d, data/model_config/models/SCDM/spatial_manipulators/CAROCA/CAROCA_cables.xml, cable set original (via cdprkit shared/robots/caroca_caspr.yaml)"
frame: world
cables:
  - name: cable_1
    anchor: [1.659, -2.850, 3.221]
    platform: [0.16, 0.14, 0.105]
  - name: cable_2
    anchor: [1.350, -3.159, 3.221]
    platform: [-0.13, -0.21, -0.105]
  - name: cable_3
    anchor: [-1.350, -3.159, 3.221]
    platform: [0.13, -0.21, 0.105]
  - name: cable_4
    anchor: [-1.659, -2.850, 3.221]
    platform: [-0.16, 0.14, -0.105]
  - name: cable_5
    anchor: [-1.659, 2.850, 3.221]
    platform: [-0.16, -0.14, 0.105]
  - name: cable_6
    anchor: [-1.350, 3.159, 3.221]
    platform: [0.13, 0.21, -0.105]
  - name: cable_7
    anchor: [1.359, 3.159, 3.221]
    platform: [-0.13, 0.21, 0.105]
  - name: cable_8
    anchor: [1.659, 2.850, 3.221]
    platform: [0.16, -0.14, -0.105]
workspace:
  position_min: [-1.0, -2.2, 0.5]
  position_max: [1.0, 2.2, 2.5]
  rotation_min_deg: [-15.0, -15.0, -15.0]
  rotation_max_deg: [15.0, 15.0, 15.0]
