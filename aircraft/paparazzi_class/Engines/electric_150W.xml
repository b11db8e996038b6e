<?xml version="1.0"?>
<!-- uavguide Paparazzi-class airframe: brushless electric motor, 150 W shaft power at full
     throttle (sized so that maximum level speed is about 20 m/s; see ../FIGURES.md). -->
<electric_engine name="electric_150W">
  <power unit="WATTS"> 150.0 </power>
</electric_engine>
