# NIST RoboCrane, 6 cables, suspended, octahedral (Stewart-like): two cables leave each of the 3 anchors for
# two different platform points, and two cables meet at each of the 3 platform points.
#
# Numbers: copied verbatim from cdprkit shared/robots/nist_robocrane_caspr.yaml, cable set 'original'
#   (original source: darwinlau/CASPR @ a6971eeb65c4167ac856d147fc37443b07d0010d,
#   data/model_config/models/SCDM/spatial_manipulators/NIST_ROBOCRANE/NIST_RoboCrane_cables.xml).
#   Robot: J. S. Albus, R. V. Bostelman and N. Dagalakis, "The NIST RoboCrane", J. Robot. Syst. 10(5),
#   pp. 709-724, 1993. CASPR's model is idealised (equilateral triangles: anchors on a circle of radius
#   3.4641 m at z = 3, platform points on a circle of radius 0.866 m).
#   Numbering: cable_1..cable_6 = CASPR "cable 1".."cable 6"; a_i in the world frame, b_i in the platform frame.
# Convention (cdprkit): R = Rx(a)*Ry(b)*Rz(c) (XYZ angles); l_i = || a_i - r - R b_i ||, metres. CASPR's
#   SPATIAL_EULER_XYZ joint is the same convention.
#
# Workspace (no source gives one; CASPR's q_min/q_max are joint bounds, ±3 m and ±180 deg): the anchors' x-y hull
#   is an equilateral triangle with inradius 1.732 m, and the platform's points lie 0.866 m from its centre, so
#   the platform centre must stay within 1.732 - 0.866 = 0.866 m of the vertical axis: x, y in [-0.6, 0.6]
#   (corner 0.85 m from the axis). Height: platform origin from 0.5 m above the ground to 2.0 m, well below the
#   anchor plane z = 3. Rotation ±10 deg about each axis. Check (20,000 sampled poses and the box corners): every
#   platform point stays inside the prism over the anchors' triangle (at least 0.05 m from its sides), between
#   0.29 m and 2.21 m high.
name: nist-robocrane
description: "NIST RoboCrane, 6 cables, suspended octahedral layout (shared anchors, shared platform points), CASPR model"
source: "Albus, Bostelman, Dagalakis, The NIST RoboCrane, J. Robot. Syst. 10(5) 1993; numbers from darwinlau/CASPR @ a6971eeb65c4167ac856d147fc37443b07d0010d, data/model_config/models/SCDM/spatial_manipulators/NIST_ROBOCRANE/NIST_RoboCrane_cables.xml (via cdprkit shared/robots/nist_robocrane_caspr.yaml)"
frame: world
cables:
  - name: cable_1
    anchor: [-3.0, -1.7321, 3.0]
    platform: [0.0, -0.8660, 0.0]
  - name: cable_2
    anchor: [-3.0, -1.7321, 3.0]
    platform: [-0.75, 0.4330, 0.0]
  - name: cable_3
    anchor: [3.0, -1.7321, 3.0]
    platform: [0.0, -0.8660, 0.0]
  - name: cable_4
    anchor: [3.0, -1.7321, 3.0]
    platform: [0.75, 0.4330, 0.0]
  - name: cable_5
    anchor: [0.0, 3.4642, 3.0]
    platform: [-0.75, 0.4330, 0.0]
  - name: cable_6
    anchor: [0.0, 3.4642, 3.0]
    platform: [0.75, 0.4330, 0.0]
workspace:
  position_min: [-0.6, -0.6, 0.5]
  position_max: [0.6, 0.6, 2.0]
  rotation_min_deg: [-10.0, -10.0, -10.0]
  rotation_max_deg: [10.0, 10.0, 10.0]
