# FAST, the five-hundred-metre aperture spherical radio telescope (Guizhou): its feed cabin hangs from 6 cables
# whose winch towers stand on a 600 m circle; pairs of cables share each of the cabin's 3 attachment points.
#
# Numbers: copied verbatim from cdprkit shared/robots/fast_telescope_caspr.yaml, cable set 'original' (original
#   source: darwinlau/CASPR @ a6971eeb65c4167ac856d147fc37443b07d0010d,
#   data/model_config/models/SCDM/spatial_manipulators/FAST/FAST_cables.xml). Robot: R. Nan, D. Li, C. Jin,
#   Q. Wang et al., "The five-hundred-meter aperture spherical radio telescope (FAST) project", Int. J. Mod.
#   Phys. D 20(6), pp. 989-1024, 2011. CASPR's model is idealised: anchors on a circle of radius 300 m at
#   z = 270 m, 60 deg apart; cabin points on a circle of radius 6.5 m.
#   Numbering: cable_1..cable_6 = CASPR "cable 1".."cable 6".
# Convention (cdprkit): R = Rx(a)*Ry(b)*Rz(c) (XYZ angles); l_i = || a_i - r - R b_i ||, metres (CASPR's
#   SPATIAL_EULER_XYZ is the same).
#
# Workspace (no source gives one here; CASPR's q_min/q_max are ±300 m, 0..250 m, ±180 deg): the anchors' x-y
#   hull is a regular hexagon with inradius 300 cos 30 deg = 259.8 m. Box: x, y [-100, 100] m and z [100, 200] m,
#   a central block under the towers (the cabin stays 70 m or more below them), ±10 deg about each axis. Check
#   (20,000 sampled poses and the box corners): every cabin point stays inside the prism over the anchors'
#   hexagon, more than 100 m from its sides and at least 68 m below the anchor plane. The lengths are hundreds
#   of metres, so every error figure of this design is on that scale. Near the top of the box, tilted, the
#   design is ill-conditioned (`cdprkit check` reports where): the cabin's 6.5 m radius is small beside
#   cables 150-300 m long.
name: fast-telescope
description: "FAST radio telescope feed cabin, 6 cables, suspended, 300 m towers, shared platform points (CASPR model)"
source: "Nan et al., The five-hundred-meter aperture spherical radio telescope (FAST) project, Int. J. Mod. Phys. D 20(6) 2011; numbers from darwinlau/CASPR @ a6971eeb65c4167ac856d147fc37443b07d0010d, data/model_config/models/SCDM/spatial_manipulators/FAST/FAST_cables.xml (via cdprkit shared/robots/fast_telescope_caspr.yaml)"
frame: world
cables:
  - name: cable_1
    anchor: [259.8076, 150.0, 270.0]
    platform: [3.25, 5.6292, 0.0]
  - name: cable_2
    anchor: [0.0, 300.0, 270.0]
    platform: [3.25, 5.6292, 0.0]
  - name: cable_3
    anchor: [-259.8076, 150.0, 270.0]
    platform: [-6.5, 0.0, 0.0]
  - name: cable_4
    anchor: [-259.8076, -150.0, 270.0]
    platform: [-6.5, 0.0, 0.0]
  - name: cable_5
    anchor: [0.0, -300.0, 270.0]
    platform: [3.25, -5.6292, 0.0]
  - name: cable_6
    anchor: [259.8076, -150.0, 270.0]
    platform: [3.25, -5.6292, 0.0]
workspace:
  position_min: [-100.0, -100.0, 100.0]
  position_max: [100.0, 100.0, 200.0]
  rotation_min_deg: [-10.0, -10.0, -10.0]
  rotation_max_deg: [10.0, 10.0, 10.0]
