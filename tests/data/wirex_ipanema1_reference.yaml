# Fixed inverse-kinematics reference values for the IPAnema 1 nominal design (geometries/ipanema1.yaml).
# Source: WireX unit tests, gldkhoward/WireX @ 8a0db46613b6227b7c1898b9128e3eddea4b08eb,
#   wirex-master/Scripts/wcUnitTest.py (A. Pott), as collected in shared/robots/fk_ik_reference_cases.yaml.
# Numbers copied verbatim.
ik_1:
  position: [0, 0, 1]
  rotation_xyz: [0, 0, 0]
  lengths: [2.6148040079516472, 2.6148040079516472, 2.6148040079516472, 2.6148040079516472, 2.6148040079516472, 2.6148040079516472, 2.6148040079516472, 2.6148040079516472]
ik_2:
  position: [0.1, 0.2, 1.0]
  rotation_xyz: [0, 0, 0]
  lengths: [2.5882812830138846, 2.433762519228201, 2.659924810967408, 2.8019992862240346, 2.5882812830138846, 2.433762519228201, 2.659924810967408, 2.8019992862240346]
