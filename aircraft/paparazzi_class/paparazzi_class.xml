<?xml version="1.0"?>
<!--
  uavguide Paparazzi-class fixed-wing (0.85 kg, 1.2 m span, nominal 11.5 m/s).
  Written for uavguide from the published Eternity-class Paparazzi figures, scaled as listed in
  FIGURES.md next to this file. SI units throughout (unit attributes).
  Structural frame: x aft, y right, z up, origin at the propeller hub.
  Sign conventions (JSBSim): positive elevator = trailing edge down (nose down);
  positive left aileron = left trailing edge down (roll right); right aileron = -left;
  positive rudder gives positive (nose-right) yaw moment via Cn_dr > 0.
-->
<fdm_config name="paparazzi_class" version="2.0" release="ALPHA"
            xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
            xsi:noNamespaceSchemaLocation="http://jsbsim.sourceforge.net/JSBSim.xsd">

  <fileheader>
    <author>uavguide</author>
    <description>Small Paparazzi-class electric fixed-wing for guidance SITL</description>
    <note>Figures and their scaling: FIGURES.md</note>
  </fileheader>

  <metrics>
    <wingarea unit="M2"> 0.228 </wingarea>
    <wingspan unit="M"> 1.2 </wingspan>
    <chord unit="M"> 0.190 </chord>
    <htailarea unit="M2"> 0.031 </htailarea>
    <htailarm unit="M"> 0.54 </htailarm>
    <vtailarea unit="M2"> 0.0189 </vtailarea>
    <vtailarm unit="M"> 0.60 </vtailarm>
    <location name="AERORP" unit="M"> <x> 0.25 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
    <location name="EYEPOINT" unit="M"> <x> 0.10 </x> <y> 0.0 </y> <z> 0.03 </z> </location>
    <location name="VRP" unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
  </metrics>

  <mass_balance>
    <ixx unit="KG*M2"> 0.1088 </ixx>
    <iyy unit="KG*M2"> 0.0454 </iyy>
    <izz unit="KG*M2"> 0.1451 </izz>
    <ixy unit="KG*M2"> 0.0 </ixy>
    <ixz unit="KG*M2"> 0.0 </ixz>
    <iyz unit="KG*M2"> 0.0 </iyz>
    <emptywt unit="KG"> 0.85 </emptywt>
    <location name="CG" unit="M"> <x> 0.25 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
  </mass_balance>

  <ground_reactions>
    <!-- Three skid points so the model loads and can rest on the ground; it is
         normally initialised in the air. Spring: about 2 cm static deflection. -->
    <contact type="BOGEY" name="NOSE">
      <location unit="M"> <x> 0.05 </x> <y> 0.0 </y> <z> -0.10 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <rolling_friction> 0.05 </rolling_friction>
      <spring_coeff unit="N/M"> 300.0 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 20.0 </damping_coeff>
      <max_steer unit="DEG"> 0.0 </max_steer>
      <brake_group> NONE </brake_group>
      <retractable> 0 </retractable>
    </contact>
    <contact type="BOGEY" name="LEFT_MAIN">
      <location unit="M"> <x> 0.30 </x> <y> -0.12 </y> <z> -0.10 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <rolling_friction> 0.05 </rolling_friction>
      <spring_coeff unit="N/M"> 300.0 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 20.0 </damping_coeff>
      <max_steer unit="DEG"> 0.0 </max_steer>
      <brake_group> NONE </brake_group>
      <retractable> 0 </retractable>
    </contact>
    <contact type="BOGEY" name="RIGHT_MAIN">
      <location unit="M"> <x> 0.30 </x> <y> 0.12 </y> <z> -0.10 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <rolling_friction> 0.05 </rolling_friction>
      <spring_coeff unit="N/M"> 300.0 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 20.0 </damping_coeff>
      <max_steer unit="DEG"> 0.0 </max_steer>
      <brake_group> NONE </brake_group>
      <retractable> 0 </retractable>
    </contact>
  </ground_reactions>

  <propulsion>
    <engine file="electric_150W">
      <!-- tractor motor at the nose; JSBSim uses the thruster location/orientation -->
      <thruster file="prop_6x4">
        <sense> 1 </sense>
        <location unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
        <orient unit="DEG"> <roll> 0.0 </roll> <pitch> 0.0 </pitch> <yaw> 0.0 </yaw> </orient>
      </thruster>
    </engine>
  </propulsion>

  <!-- uavguide inner-loop autopilot (Systems/autopilot.xml): runs before the FCS each step;
       its ap/*-out-norm outputs are added to the channels below (all 0 while ap/engage = 0) -->
  <system file="autopilot"/>

  <flight_control name="FCS">
    <channel name="Pitch">
      <summer name="fcs/pitch-trim-sum">
        <input> fcs/elevator-cmd-norm </input>
        <input> fcs/pitch-trim-cmd-norm </input>
        <input> ap/elevator-out-norm </input>
        <clipto> <min> -1 </min> <max> 1 </max> </clipto>
      </summer>
      <!-- elevator -20 deg (trailing edge up) / +15 deg (trailing edge down) -->
      <aerosurface_scale name="fcs/elevator-control">
        <input> fcs/pitch-trim-sum </input>
        <range> <min> -0.349066 </min> <max> 0.261799 </max> </range>
        <output> fcs/elevator-pos-rad </output>
      </aerosurface_scale>
    </channel>

    <channel name="Roll">
      <summer name="fcs/roll-trim-sum">
        <input> fcs/aileron-cmd-norm </input>
        <input> fcs/roll-trim-cmd-norm </input>
        <input> ap/aileron-out-norm </input>
        <clipto> <min> -1 </min> <max> 1 </max> </clipto>
      </summer>
      <!-- aileron +-20 deg -->
      <aerosurface_scale name="fcs/left-aileron-control">
        <input> fcs/roll-trim-sum </input>
        <range> <min> -0.349066 </min> <max> 0.349066 </max> </range>
        <output> fcs/left-aileron-pos-rad </output>
      </aerosurface_scale>
      <pure_gain name="fcs/right-aileron-control">
        <input> fcs/left-aileron-pos-rad </input>
        <gain> -1.0 </gain>
        <output> fcs/right-aileron-pos-rad </output>
      </pure_gain>
    </channel>

    <channel name="Yaw">
      <summer name="fcs/yaw-trim-sum">
        <input> fcs/rudder-cmd-norm </input>
        <input> fcs/yaw-trim-cmd-norm </input>
        <input> ap/rudder-out-norm </input>
        <clipto> <min> -1 </min> <max> 1 </max> </clipto>
      </summer>
      <!-- rudder +-27 deg -->
      <aerosurface_scale name="fcs/rudder-control">
        <input> fcs/yaw-trim-sum </input>
        <range> <min> -0.471239 </min> <max> 0.471239 </max> </range>
        <output> fcs/rudder-pos-rad </output>
      </aerosurface_scale>
    </channel>

    <channel name="Throttle">
      <!-- the autopilot's throttle replaces the pilot's while ap/engage = 1 -->
      <switch name="fcs/throttle-select">
        <default value="fcs/throttle-cmd-norm"/>
        <test logic="AND" value="ap/throttle-out-norm">
          ap/engage GE 0.5
        </test>
      </switch>
      <pure_gain name="fcs/throttle-control">
        <input> fcs/throttle-select </input>
        <gain> 1.0 </gain>
        <clipto> <min> 0 </min> <max> 1 </max> </clipto>
        <output> fcs/throttle-pos-norm </output>
      </pure_gain>
    </channel>
  </flight_control>

  <aerodynamics>
    <!-- Alpha tables: the published Eternity-class curves shifted by +0.05 rad in alpha
         (wing incidence re-referenced to the body x axis, see FIGURES.md) so that the
         11.5 m/s trim sits at a positive body alpha. Values outside the published range
         are assumptions (FIGURES.md). -->
    <axis name="LIFT">
      <function name="aero/force/lift_alpha">
        <description>Lift due to alpha</description>
        <product>
          <property> aero/qbar-area </property>
          <table>
            <independentVar lookup="row"> aero/alpha-rad </independentVar>
            <tableData>
              -0.250  -0.450
              -0.150  -0.300
              -0.075   0.000
               0.050   0.500
               0.190   1.060
               0.240   1.060
               0.300   0.920
               0.400   0.780
               0.650   0.650
            </tableData>
          </table>
        </product>
      </function>
      <function name="aero/force/lift_elevator">
        <description>Lift due to elevator (CL_de)</description>
        <product>
          <property> aero/qbar-area </property>
          <property> fcs/elevator-pos-rad </property>
          <value> 0.251 </value>
        </product>
      </function>
    </axis>

    <axis name="DRAG">
      <function name="aero/force/drag_alpha">
        <description>Drag due to alpha (whole polar)</description>
        <product>
          <property> aero/qbar-area </property>
          <table>
            <independentVar lookup="row"> aero/alpha-rad </independentVar>
            <tableData>
              -0.250   0.120
              -0.150   0.060
              -0.0547  0.030
               0.0500  0.050
               0.1198  0.080
               0.1896  0.105
               0.2245  0.160
               0.3000  0.240
               0.4000  0.380
               0.6500  0.800
            </tableData>
          </table>
        </product>
      </function>
    </axis>

    <axis name="SIDE">
      <function name="aero/force/side_beta">
        <description>Side force due to beta (CY_beta)</description>
        <product>
          <property> aero/qbar-area </property>
          <property> aero/beta-rad </property>
          <value> -0.208 </value>
        </product>
      </function>
    </axis>

    <axis name="ROLL">
      <function name="aero/moment/roll_beta">
        <description>Roll moment due to beta (Cl_beta)</description>
        <product>
          <property> aero/qbar-area </property>
          <property> metrics/bw-ft </property>
          <property> aero/beta-rad </property>
          <value> -0.094 </value>
        </product>
      </function>
      <function name="aero/moment/roll_damp">
        <description>Roll damping (Cl_p)</description>
        <product>
          <property> aero/qbar-area </property>
          <property> metrics/bw-ft </property>
          <property> aero/bi2vel </property>
          <property> velocities/p-aero-rad_sec </property>
          <value> -0.466 </value>
        </product>
      </function>
      <function name="aero/moment/roll_yaw_rate">
        <description>Roll moment due to yaw rate (Cl_r)</description>
        <product>
          <property> aero/qbar-area </property>
          <property> metrics/bw-ft </property>
          <property> aero/bi2vel </property>
          <property> velocities/r-aero-rad_sec </property>
          <value> 0.135 </value>
        </product>
      </function>
      <function name="aero/moment/roll_aileron">
        <description>Roll moment due to aileron (Cl_da)</description>
        <product>
          <property> aero/qbar-area </property>
          <property> metrics/bw-ft </property>
          <property> fcs/left-aileron-pos-rad </property>
          <value> 0.297 </value>
        </product>
      </function>
    </axis>

    <axis name="PITCH">
      <function name="aero/moment/pitch_alpha">
        <description>Pitch moment due to alpha (Cm_alpha, Cm0 = 0)</description>
        <product>
          <property> aero/qbar-area </property>
          <property> metrics/cbarw-ft </property>
          <property> aero/alpha-rad </property>
          <value> -0.32 </value>
        </product>
      </function>
      <function name="aero/moment/pitch_elevator">
        <description>Pitch moment due to elevator (Cm_de)</description>
        <product>
          <property> aero/qbar-area </property>
          <property> metrics/cbarw-ft </property>
          <property> fcs/elevator-pos-rad </property>
          <value> -0.68 </value>
        </product>
      </function>
      <function name="aero/moment/pitch_damp">
        <description>Pitch damping (Cm_q)</description>
        <product>
          <property> aero/qbar-area </property>
          <property> metrics/cbarw-ft </property>
          <property> aero/ci2vel </property>
          <property> velocities/q-aero-rad_sec </property>
          <value> -8.06 </value>
        </product>
      </function>
      <function name="aero/moment/pitch_alphadot">
        <description>Pitch moment due to alpha rate (Cm_alphadot)</description>
        <product>
          <property> aero/qbar-area </property>
          <property> metrics/cbarw-ft </property>
          <property> aero/ci2vel </property>
          <property> aero/alphadot-rad_sec </property>
          <value> -6.41 </value>
        </product>
      </function>
    </axis>

    <axis name="YAW">
      <function name="aero/moment/yaw_beta">
        <description>Yaw moment due to beta (Cn_beta)</description>
        <product>
          <property> aero/qbar-area </property>
          <property> metrics/bw-ft </property>
          <property> aero/beta-rad </property>
          <value> 0.052 </value>
        </product>
      </function>
      <function name="aero/moment/yaw_damp">
        <description>Yaw damping (Cn_r)</description>
        <product>
          <property> aero/qbar-area </property>
          <property> metrics/bw-ft </property>
          <property> aero/bi2vel </property>
          <property> velocities/r-aero-rad_sec </property>
          <value> -0.091 </value>
        </product>
      </function>
      <function name="aero/moment/yaw_rudder">
        <description>Yaw moment due to rudder (Cn_dr)</description>
        <product>
          <property> aero/qbar-area </property>
          <property> metrics/bw-ft </property>
          <property> fcs/rudder-pos-rad </property>
          <value> 0.043 </value>
        </product>
      </function>
      <function name="aero/moment/yaw_aileron">
        <description>Adverse yaw due to aileron (Cn_da)</description>
        <product>
          <property> aero/qbar-area </property>
          <property> metrics/bw-ft </property>
          <property> fcs/left-aileron-pos-rad </property>
          <value> -0.021 </value>
        </product>
      </function>
    </axis>
  </aerodynamics>
</fdm_config>
