<?xml version="1.0"?>
<!-- uavguide Paparazzi-class airframe: fixed-pitch 6x4 propeller, two blades.
     C_T: 0.078 at J = 0 falling linearly to 0 at J = 0.97 (the published Eternity-class figures, FIGURES.md);
     beyond that, windmilling values are an assumption.
     C_P: 0.090 at J = 0 (the published Eternity-class figures, FIGURES.md); the fall with J is an assumption
     (see ../FIGURES.md).
     ixx: polar inertia of everything that turns, propeller 1.4e-5 (a 10 g two-blade 6x4:
     8 g of tapered blades + a 2 g hub) + motor rotor 0.3e-5 (outrunner bell); derivation in
     ../FIGURES.md. JSBSim's own trim cannot settle a propeller this light; trim with
     uavguide.sim.jsbsim_airframe.trim_level. -->
<propeller name="prop_6x4">
  <ixx unit="KG*M2"> 1.7e-5 </ixx>
  <diameter unit="M"> 0.1524 </diameter>
  <numblades> 2 </numblades>
  <gearratio> 1.0 </gearratio>
  <table name="C_THRUST" type="internal">
    <tableData>
      0.00   0.0780
      0.20   0.0619
      0.40   0.0458
      0.60   0.0298
      0.80   0.0137
      0.97   0.0000
      1.20  -0.0200
      1.50  -0.0500
    </tableData>
  </table>
  <table name="C_POWER" type="internal">
    <tableData>
      0.00   0.0900
      0.20   0.0880
      0.40   0.0820
      0.60   0.0700
      0.80   0.0520
      1.00   0.0300
      1.20   0.0050
      1.50  -0.0300
    </tableData>
  </table>
</propeller>
