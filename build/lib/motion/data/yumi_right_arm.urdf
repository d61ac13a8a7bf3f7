<?xml version="1.0"?>
<!-- ABB YuMi (IRB 14000), right arm only, authored for pickcell from published kinematics:
     joint origins, axes and limits of OrebroUniversity/yumi yumi_description/urdf/yumi.urdf @fb7f57d
     as gathered in shared/FACTS.md 1.3 (facts, not a copied file). Geometry is simple cylinders
     between joint origins; link masses are placeholders (2 kg, body 15 kg) as in the source. -->
<robot name="yumi_right_arm">
  <link name="yumi_body">
    <inertial><mass value="15.0"/><origin xyz="0 0 0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 0.2"/><geometry><box size="0.16 0.22 0.4"/></geometry><material name="yumi_grey"><color rgba="0.85 0.85 0.85 1"/></material></visual>
    <collision><origin xyz="0 0 0.2"/><geometry><box size="0.16 0.22 0.4"/></geometry></collision>
  </link>
  <joint name="yumi_joint_1_r" type="revolute">
    <parent link="yumi_body"/>
    <child link="yumi_link_1_r"/>
    <origin xyz="0.05355 -0.0725 0.41492" rpy="-0.9795 -0.5682 -2.3155"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.94088" upper="2.94088" effort="300" velocity="3.1416"/>
  </joint>
  <link name="yumi_link_1_r">
    <inertial><mass value="2.0"/><origin xyz="0 0 0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0.01500 0.00000 0.05000" rpy="0.00000 0.29146 0.00000"/><geometry><cylinder radius="0.035" length="0.10440"/></geometry><material name="yumi_grey"><color rgba="0.85 0.85 0.85 1"/></material></visual>
    <collision><origin xyz="0.01500 0.00000 0.05000" rpy="0.00000 0.29146 0.00000"/><geometry><cylinder radius="0.035" length="0.10440"/></geometry></collision>
  </link>
  <joint name="yumi_joint_2_r" type="revolute">
    <parent link="yumi_link_1_r"/>
    <child link="yumi_link_2_r"/>
    <origin xyz="0.03 0.0 0.1" rpy="1.570796 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.50455" upper="0.75922" effort="300" velocity="3.1416"/>
  </joint>
  <link name="yumi_link_2_r">
    <inertial><mass value="2.0"/><origin xyz="0 0 0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="-0.01500 0.08642 0.00000" rpy="-1.57080 -0.17187 0.17187"/><geometry><cylinder radius="0.035" length="0.17541"/></geometry><material name="yumi_grey"><color rgba="0.85 0.85 0.85 1"/></material></visual>
    <collision><origin xyz="-0.01500 0.08642 0.00000" rpy="-1.57080 -0.17187 0.17187"/><geometry><cylinder radius="0.035" length="0.17541"/></geometry></collision>
  </link>
  <joint name="yumi_joint_7_r" type="revolute">
    <parent link="yumi_link_2_r"/>
    <child link="yumi_link_3_r"/>
    <origin xyz="-0.03 0.17283 0.0" rpy="-1.570796 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.94088" upper="2.94088" effort="300" velocity="3.1416"/>
  </joint>
  <link name="yumi_link_3_r">
    <inertial><mass value="2.0"/><origin xyz="0 0 0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="-0.02094 0.00000 0.03936" rpy="0.00000 -0.48888 0.00000"/><geometry><cylinder radius="0.035" length="0.08918"/></geometry><material name="yumi_grey"><color rgba="0.85 0.85 0.85 1"/></material></visual>
    <collision><origin xyz="-0.02094 0.00000 0.03936" rpy="0.00000 -0.48888 0.00000"/><geometry><cylinder radius="0.035" length="0.08918"/></geometry></collision>
  </link>
  <joint name="yumi_joint_3_r" type="revolute">
    <parent link="yumi_link_3_r"/>
    <child link="yumi_link_4_r"/>
    <origin xyz="-0.04188 0.0 0.07873" rpy="1.570796 -1.570796 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.15548" upper="1.39626" effort="300" velocity="3.1416"/>
  </joint>
  <link name="yumi_link_4_r">
    <inertial><mass value="2.0"/><origin xyz="0 0 0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0.02025 0.08231 0.00000" rpy="-1.57080 0.24124 -0.24124"/><geometry><cylinder radius="0.035" length="0.16952"/></geometry><material name="yumi_grey"><color rgba="0.85 0.85 0.85 1"/></material></visual>
    <collision><origin xyz="0.02025 0.08231 0.00000" rpy="-1.57080 0.24124 -0.24124"/><geometry><cylinder radius="0.035" length="0.16952"/></geometry></collision>
  </link>
  <joint name="yumi_joint_4_r" type="revolute">
    <parent link="yumi_link_4_r"/>
    <child link="yumi_link_5_r"/>
    <origin xyz="0.0405 0.16461 0.0" rpy="-1.570796 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-5.06145" upper="5.06145" effort="300" velocity="6.9813"/>
  </joint>
  <link name="yumi_link_5_r">
    <inertial><mass value="2.0"/><origin xyz="0 0 0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="-0.01350 0.00000 0.05019" rpy="0.00000 -0.26273 0.00000"/><geometry><cylinder radius="0.028" length="0.10396"/></geometry><material name="yumi_grey"><color rgba="0.85 0.85 0.85 1"/></material></visual>
    <collision><origin xyz="-0.01350 0.00000 0.05019" rpy="0.00000 -0.26273 0.00000"/><geometry><cylinder radius="0.028" length="0.10396"/></geometry></collision>
  </link>
  <joint name="yumi_joint_5_r" type="revolute">
    <parent link="yumi_link_5_r"/>
    <child link="yumi_link_6_r"/>
    <origin xyz="-0.027 0.0 0.10039" rpy="1.570796 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.53589" upper="2.40855" effort="300" velocity="6.9813"/>
  </joint>
  <link name="yumi_link_6_r">
    <inertial><mass value="2.0"/><origin xyz="0 0 0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0.01350 0.01450 0.00000" rpy="-1.57080 0.74970 -0.74970"/><geometry><cylinder radius="0.028" length="0.03962"/></geometry><material name="yumi_grey"><color rgba="0.85 0.85 0.85 1"/></material></visual>
    <collision><origin xyz="0.01350 0.01450 0.00000" rpy="-1.57080 0.74970 -0.74970"/><geometry><cylinder radius="0.028" length="0.03962"/></geometry></collision>
  </link>
  <joint name="yumi_joint_6_r" type="revolute">
    <parent link="yumi_link_6_r"/>
    <child link="yumi_link_7_r"/>
    <origin xyz="0.027 0.029 0.0" rpy="-1.570796 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.9968" upper="3.9968" effort="300" velocity="6.9813"/>
  </joint>
  <link name="yumi_link_7_r">
    <inertial><mass value="2.0"/><origin xyz="0 0 0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0.00000 0.00000 0.00350" rpy="0.00000 -0.00000 0.00000"/><geometry><cylinder radius="0.028" length="0.00700"/></geometry><material name="yumi_grey"><color rgba="0.85 0.85 0.85 1"/></material></visual>
    <collision><origin xyz="0.00000 0.00000 0.00350" rpy="0.00000 -0.00000 0.00000"/><geometry><cylinder radius="0.028" length="0.00700"/></geometry></collision>
  </link>
  <joint name="yumi_flange_r_joint" type="fixed">
    <parent link="yumi_link_7_r"/>
    <child link="yumi_flange_r"/>
    <origin xyz="0 0 0.007" rpy="0 0 3.14159265359"/>
  </joint>
  <link name="yumi_flange_r">
    <inertial><mass value="0.01"/><origin xyz="0 0 0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
</robot>
