<?xml version="1.0"?>
<!--
  uavguide inner-loop flight controller for the Paparazzi-class airframe.
  Written for uavguide (no other project's autopilot was used). Runs inside JSBSim at the
  FDM rate; the Python side (uavguide/sim/jsbsim_autopilot.py) only sets the ap/ inputs.

  Units: SI and radians on every ap/ property (the name says which). JSBSim's own
  properties are read in their native units and converted here (ft -> m: 0.3048).

  Inputs : ap/engage, ap/roll-cmd-rad, ap/pitch-cmd-rad, ap/throttle-mode, ap/thrust-cmd-norm,
           ap/airspeed-cmd-mps, ap/flight-path-cmd-rad, ap/altitude-hold, ap/altitude-cmd-m,
           ap/throttle-trim-norm, ap/pitch-trim-rad, ap/reset-integrators
  Outputs: ap/aileron-out-norm, ap/elevator-out-norm, ap/rudder-out-norm, ap/throttle-out-norm
           (added by the FCS in paparazzi_class.xml to the pilot/trim commands; throttle
           replaces fcs/throttle-cmd-norm while engaged).
  With ap/engage = 0 every output is exactly 0 and every integrator is held at 0.

  Sign conventions (JSBSim, see the model): positive aileron rolls right, positive
  elevator pitches nose down, positive rudder yaws nose right.

  Anti-windup: each integrator is a pid (kp = kd = 0) with a trigger computed just before
  it: -1 resets it to 0 (disengaged, mode not active, or ap/reset-integrators = 1),
  +1 holds it (its loop's output is saturated in the direction the error would push it),
  0 integrates. The integrator outputs are also clipped.
-->
<system name="uavguide-autopilot">

  <!-- ======================================================= interface (inputs) -->
  <property value="0"> ap/engage </property>
  <property value="0"> ap/roll-cmd-rad </property>
  <property value="0"> ap/pitch-cmd-rad </property>
  <property value="1"> ap/throttle-mode </property>
  <property value="0.289"> ap/thrust-cmd-norm </property>
  <property value="11.5"> ap/airspeed-cmd-mps </property>
  <property value="0"> ap/flight-path-cmd-rad </property>
  <property value="0"> ap/altitude-hold </property>
  <property value="100"> ap/altitude-cmd-m </property>
  <!-- throttle around which the energy controller works (set from the trim on engage) -->
  <property value="0.289"> ap/throttle-trim-norm </property>
  <!-- pitch feed-forward of the altitude-hold loop: the trim angle of attack (rad) -->
  <property value="0.0393"> ap/pitch-trim-rad </property>
  <!-- 1: reset all integrators on the next step (cleared again at the end of the step) -->
  <property value="0"> ap/reset-integrators </property>

  <!-- ======================================================= gains (tunable) -->
  <!-- roll: aileron-norm per rad of roll error, per rad/s of roll rate, per rad s -->
  <property value="1.4"> ap/gains/roll-kp </property>
  <property value="0.4"> ap/gains/roll-ki </property>
  <property value="0.16"> ap/gains/roll-kd </property>
  <!-- aileron feed-forward against the yaw-rate roll moment of a turn, (Cl_r/Cl_da)(b/2)/0.349 rad
       = 0.78 m: aileron-norm = -k r_coord / V -->
  <property value="0.78"> ap/gains/roll-yawrate-ff-m </property>
  <!-- pitch: elevator-norm per rad, per rad s, per rad/s of theta-dot; turn compensation
       elevator-norm per unit of (1/cos(phi) - 1) -->
  <property value="3.5"> ap/gains/pitch-kp </property>
  <property value="1.5"> ap/gains/pitch-ki </property>
  <property value="0.3"> ap/gains/pitch-kd </property>
  <property value="0.6"> ap/gains/pitch-turn-ff </property>
  <!-- elevator-norm per rad of alpha above the trim alpha (full Cm_alpha cancellation: 1.35) -->
  <property value="0.8"> ap/gains/pitch-kalpha </property>
  <!-- yaw: rudder-norm per rad/s of yaw-rate error (r - coordinated r), per rad of
       sideslip, per rad s of sideslip; aileron-rudder interconnect -->
  <property value="3.0"> ap/gains/yaw-kr </property>
  <property value="3.0"> ap/gains/yaw-kbeta </property>
  <property value="1.0"> ap/gains/yaw-kibeta </property>
  <property value="0.8"> ap/gains/yaw-ari </property>
  <!-- energy throttle: speed-error gain (1/s), throttle per unit of specific energy-rate
       error (dimensionless, gamma + Vdot/g), per unit s -->
  <property value="0.5"> ap/gains/speed-k </property>
  <property value="1.5"> ap/gains/energy-kp </property>
  <property value="0.5"> ap/gains/energy-ki </property>
  <!-- altitude hold: rad of gamma per m of altitude error; gamma loop pitch PI -->
  <property value="0.03"> ap/gains/alt-k </property>
  <property value="0.15"> ap/gains/gamma-max-rad </property>
  <property value="0.5"> ap/gains/gamma-kp </property>
  <property value="0.5"> ap/gains/gamma-ki </property>
  <!-- weight of the speed error in the pitch (energy-balance) loop; 0: pure gamma loop -->
  <property value="1.0"> ap/gains/balance-speed-weight </property>

  <!-- ======================================================= common signals -->
  <channel name="AP common">
    <!-- -1 (reset) when disengaged or when a reset is requested, else 0 -->
    <fcs_function name="ap/reset-trigger">
      <function>
        <ifthen>
          <or>
            <lt> <p> ap/engage </p> <v> 0.5 </v> </lt>
            <gt> <p> ap/reset-integrators </p> <v> 0.5 </v> </gt>
          </or>
          <v> -1 </v>
          <v> 0 </v>
        </ifthen>
      </function>
    </fcs_function>
    <fcs_function name="ap/airspeed-mps">
      <function>
        <max>
          <product> <p> velocities/vt-fps </p> <v> 0.3048 </v> </product>
          <v> 3.0 </v>
        </max>
      </function>
    </fcs_function>
    <!-- speed part of the energy rates (dimensionless): (k_V (V_c - V) - Vdot) / g,
         with Vdot taken as the body-axis u-dot -->
    <fcs_function name="ap/speed-rate-error">
      <function>
        <quotient>
          <difference>
            <product>
              <p> ap/gains/speed-k </p>
              <difference> <p> ap/airspeed-cmd-mps </p> <p> ap/airspeed-mps </p> </difference>
            </product>
            <product> <p> accelerations/udot-ft_sec2 </p> <v> 0.3048 </v> </product>
          </difference>
          <v> 9.80665 </v>
        </quotient>
      </function>
    </fcs_function>
    <!-- bank angle clipped to +-60 deg for the turn terms -->
    <pure_gain name="ap/phi-limited-rad">
      <input> attitude/phi-rad </input>
      <gain> 1 </gain>
      <clipto> <min> -1.0472 </min> <max> 1.0472 </max> </clipto>
    </pure_gain>
    <!-- yaw rate of a coordinated turn at this bank: r = g/V sin(phi) cos(theta) (rad/s) -->
    <fcs_function name="ap/yaw-rate-coord-rad_sec">
      <function>
        <quotient>
          <product>
            <v> 9.80665 </v>
            <sin> <p> ap/phi-limited-rad </p> </sin>
            <cos> <p> attitude/theta-rad </p> </cos>
          </product>
          <p> ap/airspeed-mps </p>
        </quotient>
      </function>
    </fcs_function>
  </channel>

  <!-- ======================================================= roll -> aileron -->
  <channel name="AP roll">
    <pure_gain name="ap/roll-cmd-limited-rad">
      <input> ap/roll-cmd-rad </input>
      <gain> 1 </gain>
      <clipto> <min> -1.0472 </min> <max> 1.0472 </max> </clipto>
    </pure_gain>
    <summer name="ap/roll-error-rad">
      <input> ap/roll-cmd-limited-rad </input>
      <input> -attitude/phi-rad </input>
    </summer>
    <fcs_function name="ap/roll-integ-trigger">
      <function>
        <ifthen>
          <lt> <p> ap/reset-trigger </p> <v> -0.5 </v> </lt>
          <v> -1 </v>
          <ifthen>
            <or>
              <and>
                <gt> <p> ap/aileron-unclipped </p> <v> 1 </v> </gt>
                <gt> <p> ap/roll-error-rad </p> <v> 0 </v> </gt>
              </and>
              <and>
                <lt> <p> ap/aileron-unclipped </p> <v> -1 </v> </lt>
                <lt> <p> ap/roll-error-rad </p> <v> 0 </v> </lt>
              </and>
            </or>
            <v> 1 </v>
            <v> 0 </v>
          </ifthen>
        </ifthen>
      </function>
    </fcs_function>
    <pid name="ap/roll-integ">
      <input> ap/roll-error-rad </input>
      <kp> 0 </kp>
      <ki> ap/gains/roll-ki </ki>
      <kd> 0 </kd>
      <trigger> ap/roll-integ-trigger </trigger>
      <clipto> <min> -0.3 </min> <max> 0.3 </max> </clipto>
    </pid>
    <fcs_function name="ap/aileron-unclipped">
      <function>
        <sum>
          <product> <p> ap/gains/roll-kp </p> <p> ap/roll-error-rad </p> </product>
          <product> <v> -1 </v> <p> ap/gains/roll-kd </p> <p> velocities/p-rad_sec </p> </product>
          <p> ap/roll-integ </p>
          <!-- cancels the roll moment of the turn's yaw rate (Cl_r): -k r_coord / V -->
          <quotient>
            <product> <v> -1 </v> <p> ap/gains/roll-yawrate-ff-m </p> <p> ap/yaw-rate-coord-rad_sec </p> </product>
            <p> ap/airspeed-mps </p>
          </quotient>
        </sum>
      </function>
    </fcs_function>
    <switch name="ap/aileron-out-norm">
      <default value="0"/>
      <test logic="AND" value="ap/aileron-unclipped">
        ap/engage GE 0.5
      </test>
      <clipto> <min> -1 </min> <max> 1 </max> </clipto>
    </switch>
  </channel>

  <!-- ======================================================= flight path / altitude -->
  <channel name="AP altitude">
    <fcs_function name="ap/altitude-error-m">
      <function>
        <difference> <p> ap/altitude-cmd-m </p> <p> position/h-sl-meters </p> </difference>
      </function>
    </fcs_function>
    <fcs_function name="ap/gamma-alt-cmd-rad">
      <function>
        <max>
          <min>
            <product> <p> ap/gains/alt-k </p> <p> ap/altitude-error-m </p> </product>
            <p> ap/gains/gamma-max-rad </p>
          </min>
          <product> <v> -1 </v> <p> ap/gains/gamma-max-rad </p> </product>
        </max>
      </function>
    </fcs_function>
    <!-- the flight-path command used by both the pitch (altitude-hold) and throttle loops -->
    <switch name="ap/gamma-cmd-rad">
      <default value="ap/flight-path-cmd-rad"/>
      <test logic="AND" value="ap/gamma-alt-cmd-rad">
        ap/altitude-hold GE 0.5
      </test>
      <clipto> <min> -0.35 </min> <max> 0.35 </max> </clipto>
    </switch>
    <summer name="ap/gamma-error-rad">
      <input> ap/gamma-cmd-rad </input>
      <input> -flight-path/gamma-rad </input>
    </summer>
    <!-- energy-balance error (altitude hold, rad): (gamma_c - gamma) - w (speed-rate error);
         pitch trades height for speed, so the throttle alone (total energy) cannot stall it -->
    <fcs_function name="ap/balance-error-rad">
      <function>
        <difference>
          <p> ap/gamma-error-rad </p>
          <product> <p> ap/gains/balance-speed-weight </p> <p> ap/speed-rate-error </p> </product>
        </difference>
      </function>
      <clipto> <min> -0.5 </min> <max> 0.5 </max> </clipto>
    </fcs_function>
    <fcs_function name="ap/gamma-integ-trigger">
      <function>
        <ifthen>
          <or>
            <lt> <p> ap/reset-trigger </p> <v> -0.5 </v> </lt>
            <lt> <p> ap/altitude-hold </p> <v> 0.5 </v> </lt>
          </or>
          <v> -1 </v>
          <ifthen>
            <or>
              <and>
                <gt> <p> ap/pitch-alt-unclipped-rad </p> <v> 0.5 </v> </gt>
                <gt> <p> ap/balance-error-rad </p> <v> 0 </v> </gt>
              </and>
              <and>
                <lt> <p> ap/pitch-alt-unclipped-rad </p> <v> -0.5 </v> </lt>
                <lt> <p> ap/balance-error-rad </p> <v> 0 </v> </lt>
              </and>
            </or>
            <v> 1 </v>
            <v> 0 </v>
          </ifthen>
        </ifthen>
      </function>
    </fcs_function>
    <pid name="ap/gamma-integ">
      <input> ap/balance-error-rad </input>
      <kp> 0 </kp>
      <ki> ap/gains/gamma-ki </ki>
      <kd> 0 </kd>
      <trigger> ap/gamma-integ-trigger </trigger>
      <clipto> <min> -0.3 </min> <max> 0.3 </max> </clipto>
    </pid>
    <!-- pitch = alpha_trim + gamma_c + PI(balance error) -->
    <fcs_function name="ap/pitch-alt-unclipped-rad">
      <function>
        <sum>
          <p> ap/pitch-trim-rad </p>
          <p> ap/gamma-cmd-rad </p>
          <product> <p> ap/gains/gamma-kp </p> <p> ap/balance-error-rad </p> </product>
          <p> ap/gamma-integ </p>
        </sum>
      </function>
    </fcs_function>
  </channel>

  <!-- ======================================================= pitch -> elevator -->
  <channel name="AP pitch">
    <switch name="ap/pitch-target-rad">
      <default value="ap/pitch-cmd-rad"/>
      <test logic="AND" value="ap/pitch-alt-unclipped-rad">
        ap/altitude-hold GE 0.5
      </test>
      <clipto> <min> -0.5 </min> <max> 0.5 </max> </clipto>
    </switch>
    <!-- command prefilter (first order, c1 = 1/tau = 4 1/s) against the PI zero's overshoot;
         while disengaged it tracks the attitude, so engaging is bumpless -->
    <switch name="ap/pitch-prefilter-in-rad">
      <default value="attitude/theta-rad"/>
      <test logic="AND" value="ap/pitch-target-rad">
        ap/engage GE 0.5
      </test>
    </switch>
    <lag_filter name="ap/pitch-target-filtered-rad">
      <input> ap/pitch-prefilter-in-rad </input>
      <c1> 4.0 </c1>
    </lag_filter>
    <summer name="ap/pitch-error-rad">
      <input> ap/pitch-target-filtered-rad </input>
      <input> -attitude/theta-rad </input>
    </summer>
    <!-- extra lift in a bank: 1/cos(phi) - 1 (phi clipped to 60 deg, so at most 1) -->
    <fcs_function name="ap/turn-comp">
      <function>
        <difference>
          <quotient> <v> 1 </v> <cos> <p> ap/phi-limited-rad </p> </cos> </quotient>
          <v> 1 </v>
        </difference>
      </function>
    </fcs_function>
    <!-- the integrator acts nose-up for a positive error, so elevator (nose-down positive)
         saturating at -1 with a positive error is its windup direction -->
    <fcs_function name="ap/pitch-integ-trigger">
      <function>
        <ifthen>
          <lt> <p> ap/reset-trigger </p> <v> -0.5 </v> </lt>
          <v> -1 </v>
          <ifthen>
            <or>
              <and>
                <lt> <p> ap/elevator-unclipped </p> <v> -1 </v> </lt>
                <gt> <p> ap/pitch-error-rad </p> <v> 0 </v> </gt>
              </and>
              <and>
                <gt> <p> ap/elevator-unclipped </p> <v> 1 </v> </gt>
                <lt> <p> ap/pitch-error-rad </p> <v> 0 </v> </lt>
              </and>
            </or>
            <v> 1 </v>
            <v> 0 </v>
          </ifthen>
        </ifthen>
      </function>
    </fcs_function>
    <pid name="ap/pitch-integ">
      <input> ap/pitch-error-rad </input>
      <kp> 0 </kp>
      <ki> ap/gains/pitch-ki </ki>
      <kd> 0 </kd>
      <trigger> ap/pitch-integ-trigger </trigger>
      <clipto> <min> -0.5 </min> <max> 0.5 </max> </clipto>
    </pid>
    <!-- theta-dot (not q) is damped, so the steady pitch rate of a level turn is not fought -->
    <fcs_function name="ap/elevator-unclipped">
      <function>
        <sum>
          <product> <v> -1 </v> <p> ap/gains/pitch-kp </p> <p> ap/pitch-error-rad </p> </product>
          <product> <v> -1 </v> <p> ap/pitch-integ </p> </product>
          <product> <p> ap/gains/pitch-kd </p> <p> velocities/thetadot-rad_sec </p> </product>
          <product> <v> -1 </v> <p> ap/gains/pitch-turn-ff </p> <p> ap/turn-comp </p> </product>
          <!-- partial cancellation of Cm_alpha about the trim alpha (less pitch droop as the
               speed, and so the alpha, changes after a pitch step) -->
          <product>
            <v> -1 </v> <p> ap/gains/pitch-kalpha </p>
            <difference> <p> aero/alpha-rad </p> <p> ap/pitch-trim-rad </p> </difference>
          </product>
        </sum>
      </function>
    </fcs_function>
    <switch name="ap/elevator-out-norm">
      <default value="0"/>
      <test logic="AND" value="ap/elevator-unclipped">
        ap/engage GE 0.5
      </test>
      <clipto> <min> -1 </min> <max> 1 </max> </clipto>
    </switch>
  </channel>

  <!-- ======================================================= yaw -> rudder -->
  <channel name="AP yaw">
    <summer name="ap/yaw-rate-error-rad_sec">
      <input> velocities/r-rad_sec </input>
      <input> -ap/yaw-rate-coord-rad_sec </input>
    </summer>
    <fcs_function name="ap/beta-integ-trigger">
      <function>
        <ifthen>
          <lt> <p> ap/reset-trigger </p> <v> -0.5 </v> </lt>
          <v> -1 </v>
          <ifthen>
            <or>
              <and>
                <gt> <p> ap/rudder-unclipped </p> <v> 1 </v> </gt>
                <gt> <p> aero/beta-rad </p> <v> 0 </v> </gt>
              </and>
              <and>
                <lt> <p> ap/rudder-unclipped </p> <v> -1 </v> </lt>
                <lt> <p> aero/beta-rad </p> <v> 0 </v> </lt>
              </and>
            </or>
            <v> 1 </v>
            <v> 0 </v>
          </ifthen>
        </ifthen>
      </function>
    </fcs_function>
    <pid name="ap/beta-integ">
      <input> aero/beta-rad </input>
      <kp> 0 </kp>
      <ki> ap/gains/yaw-kibeta </ki>
      <kd> 0 </kd>
      <trigger> ap/beta-integ-trigger </trigger>
      <clipto> <min> -0.3 </min> <max> 0.3 </max> </clipto>
    </pid>
    <!-- positive sideslip (air from the right) needs nose-right, i.e. positive rudder -->
    <fcs_function name="ap/rudder-unclipped">
      <function>
        <sum>
          <product> <v> -1 </v> <p> ap/gains/yaw-kr </p> <p> ap/yaw-rate-error-rad_sec </p> </product>
          <product> <p> ap/gains/yaw-kbeta </p> <p> aero/beta-rad </p> </product>
          <p> ap/beta-integ </p>
          <product> <p> ap/gains/yaw-ari </p> <p> ap/aileron-out-norm </p> </product>
        </sum>
      </function>
    </fcs_function>
    <switch name="ap/rudder-out-norm">
      <default value="0"/>
      <test logic="AND" value="ap/rudder-unclipped">
        ap/engage GE 0.5
      </test>
      <clipto> <min> -1 </min> <max> 1 </max> </clipto>
    </switch>
  </channel>

  <!-- ======================================================= throttle -->
  <channel name="AP throttle">
    <!-- specific total-energy-rate error (dimensionless): (gamma_c - gamma) + speed-rate error -->
    <summer name="ap/energy-rate-error">
      <input> ap/gamma-error-rad </input>
      <input> ap/speed-rate-error </input>
      <clipto> <min> -0.5 </min> <max> 0.5 </max> </clipto>
    </summer>
    <fcs_function name="ap/energy-integ-trigger">
      <function>
        <ifthen>
          <or>
            <lt> <p> ap/reset-trigger </p> <v> -0.5 </v> </lt>
            <lt> <p> ap/throttle-mode </p> <v> 0.5 </v> </lt>
          </or>
          <v> -1 </v>
          <ifthen>
            <or>
              <and>
                <gt> <p> ap/throttle-unclipped </p> <v> 1 </v> </gt>
                <gt> <p> ap/energy-rate-error </p> <v> 0 </v> </gt>
              </and>
              <and>
                <lt> <p> ap/throttle-unclipped </p> <v> 0 </v> </lt>
                <lt> <p> ap/energy-rate-error </p> <v> 0 </v> </lt>
              </and>
            </or>
            <v> 1 </v>
            <v> 0 </v>
          </ifthen>
        </ifthen>
      </function>
    </fcs_function>
    <pid name="ap/energy-integ">
      <input> ap/energy-rate-error </input>
      <kp> 0 </kp>
      <ki> ap/gains/energy-ki </ki>
      <kd> 0 </kd>
      <trigger> ap/energy-integ-trigger </trigger>
      <clipto> <min> -1 </min> <max> 1 </max> </clipto>
    </pid>
    <fcs_function name="ap/throttle-energy">
      <function>
        <sum>
          <p> ap/throttle-trim-norm </p>
          <product> <p> ap/gains/energy-kp </p> <p> ap/energy-rate-error </p> </product>
          <p> ap/energy-integ </p>
        </sum>
      </function>
    </fcs_function>
    <switch name="ap/throttle-unclipped">
      <default value="ap/thrust-cmd-norm"/>
      <test logic="AND" value="ap/throttle-energy">
        ap/throttle-mode GE 0.5
      </test>
    </switch>
    <switch name="ap/throttle-out-norm">
      <default value="0"/>
      <test logic="AND" value="ap/throttle-unclipped">
        ap/engage GE 0.5
      </test>
      <clipto> <min> 0 </min> <max> 1 </max> </clipto>
    </switch>
  </channel>

  <!-- ======================================================= end of step -->
  <channel name="AP housekeeping">
    <!-- a requested integrator reset lasts one step -->
    <pure_gain name="ap/reset-clear">
      <input> ap/reset-integrators </input>
      <gain> 0 </gain>
      <output> ap/reset-integrators </output>
    </pure_gain>
  </channel>
</system>
