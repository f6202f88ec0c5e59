# Equivalent mutants: changes no test can detect because the behaviour stays the same.
# One entry per mutant, excluded from the score by bench/mutation.py only while the
# mutant still changes the line given here:
#   module.function__mutmut_N:
#     line: the mutated line exactly as `mutmut show` prints it (the '+' side)
#     reason: why no behaviour can tell it from the original
phri_tools.metrics.x_axis_metrics__mutmut_37:
  line: "corr = float(np.mean((e + e.mean()) * (t - t.mean())) / spread) if spread > 0 else np.nan"
  reason: >-
    The deviations of the truth sum to zero, so adding the constant 2 mean(e) to the
    estimate's deviations adds 2 mean(e) * mean(t - mean(t)) = 0 to the covariance: the same
    correlation up to rounding (the tests compare to 1e-12).
compliance_controller.law.xǁComplianceLawǁreset__mutmut_11:
  line: "self.moving = np.zeros(3, )   # past the deadband, not yet below its release"
  reason: >-
    A float 0.0 where a bool False was: np.where reads both as false, and the first step
    replaces the array by the bool result of `enabled & (magnitude > threshold)`.
compliance_controller.law.xǁComplianceLawǁrun__mutmut_3:
  line: "wrenches = np.asarray(wrenches, dtype=None)"
  reason: >-
    run() hands each row to step(), which converts it to float itself; an integer array
    gives the same floats there.
compliance_controller.law.xǁComplianceLawǁstep__mutmut_6:
  line: "wrench = np.asarray(wrench, )"
  reason: >-
    The wrench's only use is `wrench - self.filtered`, with a float array: integers or
    floats, the difference is the same float array.
compliance_controller.law.xǁComplianceLawǁstep__mutmut_24:
  line: "enabled = np.asarray(p.enabled, )"
  reason: >-
    ComplianceParams.enabled is a tuple of Python bools, which numpy makes a bool array
    with or without dtype=bool.
compliance_controller.safety.x_loosening__mutmut_15:
  line: "quantity = name.rsplit('.', 2)[-1]"
  reason: >-
    The last element of rsplit is the text after the last dot whatever the maxsplit (>= 1):
    the same quantity for every name.
compliance_controller.safety.x_loosening__mutmut_20:
  line: "if quantity in LOOSER_WHEN_HIGHER and value >= before:"
  reason: >-
    Equal values were skipped two lines above (`value == before: continue`), so >= and >
    decide alike.
compliance_controller.safety.xǁRingingMonitorǁreset__mutmut_3:
  line: "self.sign = np.zeros(4)"
  reason: >-
    Only the three axes' entries are ever read or written (indices from a 3-velocity); a
    fourth zero is never looked at.
compliance_controller.safety.xǁRingingMonitorǁreset__mutmut_13:
  line: "self.count = np.zeros(3, dtype=None)"
  reason: >-
    Float counts: 0.0, 1.0, 2.0 compare with `reversals` exactly as the integers do.
compliance_controller.safety.xǁRingingMonitorǁupdate__mutmut_20:
  line: "growing = 0.0 <= self.last_swing[axis] < self.swing[axis]"
  reason: >-
    last_swing is 0 only at an axis' first reversal after a reset (later it is a swing
    beyond the significance threshold, > 0), and there the count is 1 whether that
    reversal rings or not (0 + 1, or the restart at 1).
compliance_controller.safety.xǁSupervisorǁ__init____mutmut_23:
  line: "self.latest = np.zeros(7)        # the last accepted wrench (Fx Fy Fz Tx Ty Tz)"
  reason: >-
    `latest` is read only by enable_refusal after a wrench was accepted (it refuses
    earlier with 'no wrench accepted yet'), and the first accepted wrench replaces it.
compliance_controller.safety.xǁSupervisorǁenable_refusal__mutmut_25:
  line: "wrench_components(self.latest[:4], self.latest[3:]),"
  reason: >-
    wrench_components reads force[0] and force[2] only: a fourth element in the force is
    never read.
compliance_controller.safety.xǁSupervisorǁon_wrench__mutmut_9:
  line: "force, torque = np.asarray(force, dtype=float), np.asarray(torque, )"
  reason: >-
    Every use of the torque (isfinite, the norm, the concatenation with the float force,
    wrench_components with dtype=float) gives the same result for an integer array.
force_estimator.estimator.x_out_of_range_detail__mutmut_6:
  line: "for finger, row in enumerate(np.asarray(joints, )):"
  reason: >-
    The joints reach it as a float array (the estimator refused the sample from the same
    array); without dtype=float numpy keeps those floats, and the bounds comparison and
    the {:.4g} format read an integer the same way.
force_estimator.estimator.xǁWrenchEstimatorǁ_plausible__mutmut_16:
  line: "ok = bool((current >= limits.current[0]).all() and (current < limits.current[1]).all()"
  reason: >-
    _plausible is only estimate_one's fast path: a sample it calls implausible is judged
    again by row_causes, which accepts a current on its bound (as the test of the bounds
    shows). Stricter here, the same result, a little slower.
force_estimator.estimator.xǁWrenchEstimatorǁestimate_one__mutmut_2:
  line: "cause = '' if (self._plausible(joints, current, pwm)) and False else str(self.row_causes(joints, current, pwm))"
  reason: >-
    Without the fast path every sample goes through row_causes, which gives '' for a
    plausible sample: the same causes, a little slower.
force_estimator.estimator.xǁWrenchEstimatorǁgrasping__mutmut_8:
  line: "distal = np.asarray(joints, None)[:, self.joint_roles.index('distal')]"
  reason: >-
    The joints are float angles; numpy keeps them float without the dtype, and the
    comparison with the threshold is the same.
force_estimator.estimator.xǁWrenchEstimatorǁtare__mutmut_25:
  line: "f'Tz {spread[2]:.3f} N·m over the window; at most {TARE_MAX_SPREAD[1]:g} N, '"
  reason: >-
    TARE_MAX_SPREAD[0] and [1] are both 1.0 N (Fx and Fz): the message reads the same.
gripper_driver.link.xǁSerialLinkǁ__init____mutmut_1:
  line: "now_ns=time.time_ns, reconnect_period: float = 1.5, silence_timeout: float = 1.0,"
  reason: >-
    Every SerialLink the package makes gets reconnect_period from the driver node's
    parameter of that name (serial_backend.serial_backend); the default is never used
    where a port can go missing.
gripper_driver.link.xǁSerialLinkǁ__init____mutmut_48:
  line: "self._open_error_logged = 'XXXX'"
  reason: >-
    The last open failure logged, compared with the next one's message; no message of the
    link is 'XXXX', so the first failure is logged exactly as after ''.
gripper_driver.link.xǁSerialLinkǁ_run__mutmut_2:
  line: "failure_logged = 'XXXX'"
  reason: >-
    As for _open_error_logged: the first reader failure's message ('serial reader failed:
    ...') differs from 'XXXX' as from '', so it is logged the same.
gripper_model.description.xǁSignalLimitsǁactuators_within__mutmut_5:
  line: "current, pwm = np.asarray(current, ), np.asarray(pwm, dtype=float)"
  reason: >-
    The current is only compared with the float bounds: an integer or float array gives
    the same booleans.
grip_controller.regulator.x_ratio__mutmut_7:
  line: "normal = np.maximum(np.asarray(normal, dtype=None), 0.0)"
  reason: >-
    np.maximum with the float 0.0 makes a float array of integer input too: the same
    values.
grip_controller.regulator.x_table_action__mutmut_3:
  line: "r = np.asarray(r, dtype=None)"
  reason: >-
    The ratios are only compared with the float band edges: integers or floats, the same
    booleans and the same actions.
gripper_driver.protocols.framed.xǁFrameParserǁ_frame__mutmut_48:
  line: "fingers = np.frombuffer(body, dtype=FINGER, offset=4 + SAMPLE_HEAD.size)"
  reason: >-
    The body reaching it is exactly one SAMPLE of n_fingers (its LEN was checked against
    the finger count, and n against the gripper's): what follows the header is exactly n
    FINGER records, so frombuffer reads the same n records with or without count=n.
gripper_driver.protocols.framed.xǁFrameParserǁfeed__mutmut_77:
  line: "pos += 2"
  reason: >-
    pos is at a sync pair A5 5A; the byte after it is 0x5A, which cannot start a sync, so
    resuming the search one byte later finds the same next sync.
gripper_driver.protocols.framed.xǁFrameParserǁreset__mutmut_6:
  line: "self._seen_frame = None     # bytes before the first frame after a (re)open are its tail"
  reason: >-
    _seen_frame is only tested for truth (`if self._seen_frame`), and None is false as
    False is.
force_estimator.features.x_batch__mutmut_88:
  line: "parts += [np.asarray(current, float)[start:end], np.asarray(pwm, None)[start:end]]"
  reason: >-
    The parts are stacked into one float feature matrix with the float angles; PWM read as
    integers or floats gives the same matrix.
force_estimator.features.x_batch__mutmut_100:
  line: "wrench = np.asarray(analytical, )[start:end, :3]"
  reason: >-
    The analytical wrench is the analytical model's float array; without dtype=float numpy
    keeps it as it is.
force_estimator.features.xǁFeatureStreamǁstep__mutmut_60:
  line: "parts += [np.asarray(current, None), np.asarray(pwm, float)]"
  reason: >-
    As in batch: the parts are concatenated with float angles into one float feature
    vector, whatever the current's dtype.
gripper_driver.sim.profiles.xǁProfileǁsample__mutmut_5:
  line: "t = np.asarray(t, )"
  reason: >-
    t only enters float arithmetic with the float pulse starts, lengths and tremor phases:
    integer or float times give the same wrench.
force_estimator.estimator.xǁWrenchEstimatorǁ_plausible__mutmut_5:
  line: "ok = bool((values > self._low).all() and (values <= self._high).all())"
  reason: >-
    _plausible is only estimate_one's fast path: a sample it does not pass goes through
    the full, inclusive check (input_causes), which passes a joint on its lower bound. The
    same sample is estimated, only by the slower path.
force_estimator.estimator.xǁWrenchEstimatorǁ_plausible__mutmut_18:
  line: "and (pwm > limits.pwm[0]).all() and (pwm <= limits.pwm[1]).all())"
  reason: >-
    As for the joints' bound: a PWM on its lower limit fails only the fast path, and the
    full, inclusive check (SignalLimits.actuators_within) passes it; the same estimate.
gripper_driver.link.xǁSerialLinkǁ_open__mutmut_18:
  line: "self._open_error_logged = None"
  reason: >-
    The field only answers whether the next failure's message differs from the one last
    logged; a message is always a non-empty string, so None and '' both differ from every
    one of them: the next failure after an open is logged either way.
gripper_driver.protocols.drops.x_implausible__mutmut_6:
  line: "joints = np.asarray(joints, dtype=None)"
  reason: >-
    Every caller passes float64 joints (the V8 parser's np.radians, the frame parser's
    integers scaled by 1e-6, the driver node's completed float array): asarray of a float
    array is that array, with dtype float or none.
gripper_driver.protocols.drops.x_implausible__mutmut_8:
  line: "joints = np.asarray(joints, )"
  reason: >-
    The same as mutant 6 (dtype left out instead of None): every caller's joints are float64
    already.
force_estimator.filters.xǁNoFilterǁbatch__mutmut_4:
  line: "return np.asarray(values, )"
  reason: >-
    Both callers pass float arrays (the estimator's wrench, made by np.full(..., nan); the
    contact forces' concatenated float columns): asarray returns them unchanged either way.
force_estimator.filters.xǁRandomWalkKalmanǁbatch__mutmut_5:
  line: "values = np.asarray(values, )"
  reason: >-
    The values only reach step(), which converts each row to float itself, and the output
    is its own float array (np.full of NaN): integers in would give the same floats out.
force_estimator.filters.xǁ_Gapǁrestart__mutmut_11:
  line: "return previous is None or not 0 <= self.last - previous <= RESET_GAP * 1000000001.0"
  reason: >-
    RESET_GAP is 0.1 s, so the bound moves from 100 000 000 ns to 100 000 000.1 ns: no gap
    of whole nanoseconds (stamps are integers) lies between the two.
force_estimator.analytical.xǁAnalyticalModelǁ__init____mutmut_12:
  line: "self.side = np.array([p.side for p in description.layout], )"
  reason: >-
    The sides are the ints +1 and -1, and their only use multiplies a float array: an int
    +1 or -1 times a float is the same float as 1.0 or -1.0 times it, bit for bit.
grip_controller.regulator.x_ratio__mutmut_9:
  line: "normal = np.maximum(np.asarray(normal, ), 0.0)"
  reason: >-
    np.maximum against the float 0.0 returns floats for any numeric normal force, ints
    included: the same array with or without dtype=float before it.
grip_controller.regulator.xǁGripRegulatorǁ__init____mutmut_15:
  line: "self.actions = np.zeros(n_fingers, dtype=None)"
  reason: >-
    Float zeros where int zeros were, only until the first update replaces the array by
    Table 1's int actions; the one reader, the node's grip_state, takes int(a) of each.
grip_controller.regulator.xǁGripRegulatorǁupdate__mutmut_85:
  line: "at_most = np.where(squeeze > 0, np.asarray(normal, ) * limit / squeeze, 0.0)"
  reason: >-
    Multiplied by the float limit, a normal force of ints or floats gives the same floats.
gripper_driver.sim.simulator.xǁGraspSimulatorǁ__init____mutmut_164:
  line: "self._update_memory(self.state, 1.01, first=True)"
  reason: >-
    With first=True the period enters only the servo speed, which that call does not
    return (it returns 0.0) and __init__ does not keep: the memory it sets is the same.
gripper_driver.sim.simulator.xǁGraspSimulatorǁ_update_memory__mutmut_41:
  line: "return 1.0 if first else speed"
  reason: >-
    The only call with first=True is __init__'s, which discards the return value.
gripper_driver.sim.simulator.xǁGraspSimulatorǁ_out_of_grasp__mutmut_11:
  line: "return bool(np.hypot(*out) >= self.limb.semi_z)"
  reason: >-
    The forearm's distance from its rest grasp is a solver's continuous output: it equals
    its half-thickness exactly on no sample, so > and >= decide alike.
