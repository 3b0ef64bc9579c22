# IPAnema 3 (Fraunhofer IPA), configuration "WEK" (IPAnema3-2_WEK), 8 cables, crossed layout.
#
# Numbers: copied verbatim (no rounding) from cdprkit shared/robots/ipanema3_WEK_tempel.yaml, whose header gives
#   the original source: philipptempel/matlab-tooling (same history in iswunistuttgart/matlab-tooling),
#   Data/robots/IPAnema3-2_WEK.mat at commit 3cc48e4fa61154d5be19b111316cd400d2e6b43b
#   (blob 7811bdc741d814616e3cadb38c6c2dfa9e7b1499; Winch_Positions = a_i, Platform_Anchors = b_i, column i = cable i).
#   No publication is named in that header. Pulleys (0.052 / 0.035 m) are not modelled here (point anchors).
#   Do NOT use the 3-decimal cdpyr copy (ipanema3_cdpyr_sample.yaml): its z column is shifted by one winch.
# Convention (cdprkit): R = Rx(a)*Ry(b)*Rz(c) (XYZ angles, degrees in the workspace block);
#   l_i = || a_i - r - R b_i ||, a_i = anchor (world frame), b_i = platform point (platform frame), metres.
#   The source header states cable i runs from a_i to r + R*b_i (same point-anchor model); a_i, b_i themselves
#   do not depend on the Euler-angle convention.
#
# Workspace (no source gives bounds): EXACTLY the paper's training region, a 6 x 5 x 4 m position box
#   (x span 6, y span 5, z span 4) and +-20 deg about each axis, centred at the centre of the anchors'
#   axis-aligned bounding box rounded to 2 decimals:
#     bbox min (-8.5448047, -5.5575856, -0.589861), max (8.224472, 6.4639869, 3.2502162)
#     centre (-0.16016635, 0.45320065, 1.3301776) -> (-0.16, 0.45, 1.33)
#   The paper's 4 x 4 x 3 m / +-10 deg test region fits around the same centre:
#     x [-2.16, 1.84], y [-1.55, 2.45], z [-0.17, 2.83].
#   The z span (4 m) slightly exceeds the frame's height (anchor z from -0.589861 to 3.2502162, i.e. 3.8400772 m),
#   so the box reaches a little above/below the anchors; lengths by IK are still defined there, and the paper
#   sampled this region.
name: ipanema3-wek
description: "IPAnema 3 (Fraunhofer IPA) WEK configuration, 8 cables, crossed layout"
source: "philipptempel/matlab-tooling @ 3cc48e4fa61154d5be19b111316cd400d2e6b43b, Data/robots/IPAnema3-2_WEK.mat (via cdprkit shared/robots/ipanema3_WEK_tempel.yaml)"
frame: world
cables:
  - name: cable_1
    anchor: [8.1846559, 5.6929313, 3.2029401]
    platform: [0.0608428, 0.6485251, -0.2621246]
  - name: cable_2
    anchor: [8.224472, -5.4920148, 3.236253]
    platform: [0.0608428, -0.6514749, -0.2621246]
  - name: cable_3
    anchor: [-8.4910021, -5.3220894, 3.2502162]
    platform: [-0.0704478, -0.6515998, -0.2605064]
  - name: cable_4
    anchor: [-8.5448047, 5.4636438, 3.2212875]
    platform: [-0.0704478, 0.6484002, -0.2605064]
  - name: cable_5
    anchor: [7.2083862, 6.4639869, -0.589861]
    platform: [0.0954865, 0.7491494, 0.2606765]
  - name: cable_6
    anchor: [7.8691215, -5.5575856, -0.5489828]
    platform: [0.0954865, -0.7458506, 0.2606765]
  - name: cable_7
    anchor: [-8.2707262, -5.5458119, -0.5275887]
    platform: [-0.0858814, -0.7460747, 0.2619545]
  - name: cable_8
    anchor: [-8.1924873, 5.6480909, -0.5827834]
    platform: [-0.0858814, 0.7489253, 0.2619545]
workspace:
  position_min: [-3.16, -2.05, -0.67]
  position_max: [2.84, 2.95, 3.33]
  rotation_min_deg: [-20.0, -20.0, -20.0]
  rotation_max_deg: [20.0, 20.0, 20.0]
