<?xml version="1.0"?>
<!--
  tandem: kinematics-only description of the ABB YuMi (IRB 14000), both arms.

  Written for tandem from the joint table in tandem's kinematics notes, whose numbers come from
  the Orebro University yumi_description (BSD 2-clause, commit fb7f57d, yumi.xacro and
  yumi.urdf.xacro); no file of that package is copied. Joint limits are deg * pi / 180 at full
  double precision; the degree values are believed, not verified, to match ABB's IRB 14000 axis
  data. No meshes, no inertia: tandem reads this file only to validate joint targets.

  Joint names follow ABB axis numbers; the chain order from the body is axes 1, 2, 7, 3, 4, 5, 6
  (yumi_joint_7_* is the third joint). Joint target order in tandem: right arm, then left arm,
  each in chain order.

  effort="300" in every <limit> is required by the URDF syntax only: it is a placeholder of the
  source, not ABB data, and tandem does not use it.
-->
<robot name="yumi">
  <link name="world"/>
  <link name="yumi_base_link"/>
  <link name="yumi_body"/>
  <joint name="yumi_world_joint" type="fixed">
    <parent link="world"/>
    <child link="yumi_base_link"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
  </joint>
  <joint name="yumi_base_link_to_body" type="fixed">
    <parent link="yumi_base_link"/>
    <child link="yumi_body"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <!-- right arm: yumi_body -> yumi_link_1_r ... yumi_link_7_r -> gripper_r_base -->
  <link name="yumi_link_1_r"/>
  <link name="yumi_link_2_r"/>
  <link name="yumi_link_3_r"/>
  <link name="yumi_link_4_r"/>
  <link name="yumi_link_5_r"/>
  <link name="yumi_link_6_r"/>
  <link name="yumi_link_7_r"/>
  <link name="gripper_r_base"/>
  <joint name="yumi_joint_1_r" type="revolute">
    <parent link="yumi_body"/>
    <child link="yumi_link_1_r"/>
    <origin xyz="0.05355 -0.0725 0.41492" rpy="-0.9795 -0.5682 -2.3155"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.940879789610445" upper="2.940879789610445" velocity="3.141592653589793" effort="300"/>
  </joint>
  <joint name="yumi_joint_2_r" type="revolute">
    <parent link="yumi_link_1_r"/>
    <child link="yumi_link_2_r"/>
    <origin xyz="0.03 0 0.1" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.504547476611863" upper="0.7592182246175333" velocity="3.141592653589793" effort="300"/>
  </joint>
  <joint name="yumi_joint_7_r" type="revolute">
    <parent link="yumi_link_2_r"/>
    <child link="yumi_link_3_r"/>
    <origin xyz="-0.03 0.17283 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.940879789610445" upper="2.940879789610445" velocity="3.141592653589793" effort="300"/>
  </joint>
  <joint name="yumi_joint_3_r" type="revolute">
    <parent link="yumi_link_3_r"/>
    <child link="yumi_link_4_r"/>
    <origin xyz="-0.04188 0 0.07873" rpy="1.5707963267948966 -1.5707963267948966 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.155481626212997" upper="1.3962634015954636" velocity="3.141592653589793" effort="300"/>
  </joint>
  <joint name="yumi_joint_4_r" type="revolute">
    <parent link="yumi_link_4_r"/>
    <child link="yumi_link_5_r"/>
    <origin xyz="0.0405 0.16461 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-5.061454830783555" upper="5.061454830783555" velocity="6.981317007977318" effort="300"/>
  </joint>
  <joint name="yumi_joint_5_r" type="revolute">
    <parent link="yumi_link_5_r"/>
    <child link="yumi_link_6_r"/>
    <origin xyz="-0.027 0 0.10039" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.53588974175501" upper="2.4085543677521746" velocity="6.981317007977318" effort="300"/>
  </joint>
  <joint name="yumi_joint_6_r" type="revolute">
    <parent link="yumi_link_6_r"/>
    <child link="yumi_link_7_r"/>
    <origin xyz="0.027 0.029 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.9968039870670142" upper="3.9968039870670142" velocity="6.981317007977318" effort="300"/>
  </joint>
  <joint name="yumi_link_7_r_to_gripper_r_base" type="fixed">
    <parent link="yumi_link_7_r"/>
    <child link="gripper_r_base"/>
    <origin xyz="0 0 0.007" rpy="0 0 3.141592653589793"/>
  </joint>

  <!-- left arm: yumi_body -> yumi_link_1_l ... yumi_link_7_l -> gripper_l_base -->
  <link name="yumi_link_1_l"/>
  <link name="yumi_link_2_l"/>
  <link name="yumi_link_3_l"/>
  <link name="yumi_link_4_l"/>
  <link name="yumi_link_5_l"/>
  <link name="yumi_link_6_l"/>
  <link name="yumi_link_7_l"/>
  <link name="gripper_l_base"/>
  <joint name="yumi_joint_1_l" type="revolute">
    <parent link="yumi_body"/>
    <child link="yumi_link_1_l"/>
    <origin xyz="0.05355 0.0725 0.41492" rpy="0.9781 -0.5716 2.318"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.940879789610445" upper="2.940879789610445" velocity="3.141592653589793" effort="300"/>
  </joint>
  <joint name="yumi_joint_2_l" type="revolute">
    <parent link="yumi_link_1_l"/>
    <child link="yumi_link_2_l"/>
    <origin xyz="0.03 0 0.1" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.504547476611863" upper="0.7592182246175333" velocity="3.141592653589793" effort="300"/>
  </joint>
  <joint name="yumi_joint_7_l" type="revolute">
    <parent link="yumi_link_2_l"/>
    <child link="yumi_link_3_l"/>
    <origin xyz="-0.03 0.17283 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.940879789610445" upper="2.940879789610445" velocity="3.141592653589793" effort="300"/>
  </joint>
  <joint name="yumi_joint_3_l" type="revolute">
    <parent link="yumi_link_3_l"/>
    <child link="yumi_link_4_l"/>
    <origin xyz="-0.04188 0 0.07873" rpy="1.5707963267948966 -1.5707963267948966 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.155481626212997" upper="1.3962634015954636" velocity="3.141592653589793" effort="300"/>
  </joint>
  <joint name="yumi_joint_4_l" type="revolute">
    <parent link="yumi_link_4_l"/>
    <child link="yumi_link_5_l"/>
    <origin xyz="0.0405 0.16461 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-5.061454830783555" upper="5.061454830783555" velocity="6.981317007977318" effort="300"/>
  </joint>
  <joint name="yumi_joint_5_l" type="revolute">
    <parent link="yumi_link_5_l"/>
    <child link="yumi_link_6_l"/>
    <origin xyz="-0.027 0 0.10039" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.53588974175501" upper="2.4085543677521746" velocity="6.981317007977318" effort="300"/>
  </joint>
  <joint name="yumi_joint_6_l" type="revolute">
    <parent link="yumi_link_6_l"/>
    <child link="yumi_link_7_l"/>
    <origin xyz="0.027 0.029 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.9968039870670142" upper="3.9968039870670142" velocity="6.981317007977318" effort="300"/>
  </joint>
  <joint name="yumi_link_7_l_to_gripper_l_base" type="fixed">
    <parent link="yumi_link_7_l"/>
    <child link="gripper_l_base"/>
    <origin xyz="0 0 0.007" rpy="0 0 3.141592653589793"/>
  </joint>
</robot>
