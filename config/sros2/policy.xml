<?xml version="1.0" encoding="UTF-8"?>
<!-- SROS2 access control of phri_gripper under the /gripper namespace: who may publish and
     subscribe what, who may call which service. Names are relative to the profile's ns;
     ~/ is the node's own. test/system/test_sros2_policy.py checks that each node's topics
     and services are exactly these. docs/safety.md: how a robot PC enforces it. -->
<policy version="0.2.0">
  <enclaves>
    <enclave path="/phri_gripper/gripper_driver">
      <profiles>
        <profile ns="/gripper" node="gripper_driver">
          <topics subscribe="ALLOW">
            <topic>grip_cmd</topic>
          </topics>
          <topics publish="ALLOW">
            <topic>joint_states</topic>
            <topic>actuator_current</topic>
            <topic>actuator_pwm</topic>
            <topic>ground_truth/wrench</topic>
            <topic>ground_truth/limb_pose</topic>
            <topic>~/transition_event</topic>
            <topic>/diagnostics</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/grip</service>
            <service>~/change_state</service>
            <service>~/get_state</service>
            <service>~/get_available_states</service>
            <service>~/get_available_transitions</service>
            <service>~/get_transition_graph</service>
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/get_type_description</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/phri_gripper/force_estimator">
      <profiles>
        <profile ns="/gripper" node="force_estimator">
          <!-- A learned model that reads the servos (needs_actuators) also subscribes
               actuator_current and actuator_pwm: add them for such a model. -->
          <topics subscribe="ALLOW">
            <topic>joint_states</topic>
          </topics>
          <topics publish="ALLOW">
            <topic>interaction_wrench</topic>
            <topic>contact_forces</topic>
            <topic>intent</topic>
            <topic>limb_pose</topic>
            <topic>/diagnostics</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/tare</service>
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/get_type_description</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/phri_gripper/compliance_controller">
      <profiles>
        <profile ns="/gripper" node="compliance_controller">
          <topics subscribe="ALLOW">
            <topic>interaction_wrench</topic>
            <topic>enabling_device</topic>
            <topic>protective_stop</topic>
            <topic>servo_status</topic>
            <topic>arm_pose</topic>
          </topics>
          <topics publish="ALLOW">
            <topic>twist_cmd</topic>
            <topic>/diagnostics</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/enable</service>
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/get_type_description</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/phri_gripper/grip_controller">
      <profiles>
        <profile ns="/gripper" node="grip_controller">
          <topics subscribe="ALLOW">
            <topic>contact_forces</topic>
          </topics>
          <topics publish="ALLOW">
            <topic>grip_cmd</topic>
            <topic>/diagnostics</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/enable</service>
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/get_type_description</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <!-- The hand-guiding device by the gripper: its enabling switch and its stop. The only
         publisher of either (a second one is a fault of the controller's). -->
    <enclave path="/phri_gripper/hand_guiding_device">
      <profiles>
        <profile ns="/gripper" node="hand_guiding_device">
          <topics publish="ALLOW">
            <topic>enabling_device</topic>
            <topic>protective_stop</topic>
          </topics>
        </profile>
      </profiles>
    </enclave>
    <!-- The person's operator station: arms and disarms, grips, tares, tunes. Nobody else
         may call these services, and the operator publishes nothing the arm follows. -->
    <enclave path="/phri_gripper/operator">
      <profiles>
        <profile ns="/gripper" node="operator">
          <services request="ALLOW">
            <service>compliance_controller/enable</service>
            <service>grip_controller/enable</service>
            <service>compliance_controller/set_parameters</service>
            <service>compliance_controller/get_parameters</service>
            <service>force_estimator/tare</service>
            <service>gripper_driver/grip</service>
            <service>gripper_driver/change_state</service>
            <service>gripper_driver/get_state</service>
          </services>
          <topics subscribe="ALLOW">
            <topic>/diagnostics</topic>
            <topic>twist_cmd</topic>
          </topics>
        </profile>
      </profiles>
    </enclave>
  </enclaves>
</policy>
