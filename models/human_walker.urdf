<!-- Written by spacetime.model.generators.human_walker from example-robot-data's human.urdf (Gepetto, BSD-2-Clause); regenerate rather than edit. -->
<robot name="human_36dof_ISB_model">
    <material name="body_color">
        <color rgba="0.0 0.0 0.8 1.0" />
    </material>
    <material name="body_color_R">
        <color rgba="0.8 0.0 0.0 1.0" />
    </material>
     <material name="body_color_L">
        <color rgba="0.0 0.8 0.0 1.0" />
    </material>
    <link name="middle_pelvis">
        <inertial>
            <mass value="10.65" />
            <origin xyz="0.03 -5.551115123125783e-18 -0.025" rpy="1.5707963267948963 -0.0 0.0" />
            <inertia ixx="0.08977" ixy="-0.0055" ixz="-0.0" iyy="0.09888" iyz="-0.0" izz="0.07942" />
        </inertial>
        <visual>
	        <origin xyz="0.0 -1.1102230246251566e-17 -0.05" rpy="1.5707963267948963 -0.0 0.0" />
            <geometry>
		        <mesh filename="package://example-robot-data/robots/human_description/meshes/pelvis_mesh.STL" scale="0.006430 0.005897 0.005897" />
            </geometry>
            <material name="body_color" />
        </visual>
    </link>
    <joint name="left_hip_Z" type="revolute">
        <origin xyz="0.023 0.08199999999999998 -0.10000000000000002" rpy="0.0 -0.0 0.0" />
        <axis xyz="0.0 -1.0 2.220446049250313e-16" />
        <parent link="middle_pelvis" />
        <child link="left_upperleg_virtual" />
        <limit effort="185" velocity="12.0" lower="-0.5235987755982988" upper="2.0943951023931953" />
    </joint>
    <link name="left_upperleg_virtual" />
    <joint name="left_hip_X" type="revolute">
        <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0" />
        <axis xyz="1.0 0.0 0.0" />
        <parent link="left_upperleg_virtual" />
        <child link="left_upperleg_virtual_2" />
        <limit effort="120" velocity="12.0" lower="-0.5235987755982988" upper="0.7853981633974483" />
    </joint>
    <link name="left_upperleg_virtual_2" />
    <joint name="left_hip_Y" type="revolute">
        <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0" />
        <axis xyz="0.0 -2.220446049250313e-16 -1.0" />
        <parent link="left_upperleg_virtual_2" />
        <child link="left_upperleg" />
        <limit effort="60" velocity="12.0" lower="-0.7853981633974483" upper="0.7853981633974483" />
    </joint>
    <link name="left_upperleg">
        <inertial>
            <mass value="9.22" />
            <origin xyz="-0.018 -0.014000000000000042 -0.188" rpy="1.5707963267948963 -0.0 0.0" />
            <inertia ixx="0.1497" ixy="0.00872" ixz="-0.00071" iyy="0.04005" iyz="-0.00872" izz="0.1602" />
        </inertial>
        <visual>
            <origin xyz="0.0 -1.1102230246251566e-17 -0.05" rpy="1.5707963267948963 -0.0 0.0" />
            <geometry>
                <mesh filename="package://example-robot-data/robots/human_description/meshes/upperleg_mesh.STL" scale="0.0062 0.0064 0.0069" />
            </geometry>
            <material name="body_color_L" />
        </visual>
    </link>
    <joint name="left_knee_Z" type="revolute">
        <origin xyz="0.0 -9.747758156208874e-17 -0.439" rpy="0.0 -0.0 0.0" />
        <axis xyz="0.0 1.0 -2.220446049250313e-16" />
        <parent link="left_upperleg" />
        <child link="left_lowerleg" />
        <limit effort="130" velocity="18.6" lower="0.0" upper="2.356194490192345" />
    </joint>
    <link name="left_lowerleg">
        <inertial>
            <mass value="3.6" />
            <origin xyz="-0.021 -0.0030000000000000404 -0.181" rpy="1.5707963267948963 -0.0 0.0" />
            <inertia ixx="0.05471" ixy="0.00112" ixz="0.00028" iyy="0.00698" iyz="0.00174" izz="0.05471" />
        </inertial>
        <visual>
            <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948963 -0.0 0.0" />
            <geometry>
                <mesh filename="package://example-robot-data/robots/human_description/meshes/lowerleg_mesh.STL" scale="0.0063 0.0066 0.007" />
            </geometry>
            <material name="body_color_L" />
	    </visual>
        <visual>
            <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948963 -0.0 0.0" />
            <geometry>
                <mesh filename="package://example-robot-data/robots/human_description/meshes/knee_mesh.STL" scale="0.0056 0.0056 0.0056" />
            </geometry>
            <material name="body_color_L" />
        </visual>
    </link>
    <joint name="left_ankle_Z" type="revolute">
        <origin xyz="0.0 -9.769962616701378e-17 -0.44" rpy="0.0 -0.0 0.0" />
        <axis xyz="0.0 -1.0 2.220446049250313e-16" />
        <parent link="left_lowerleg" />
        <child link="left_foot_virtual" />
        <limit effort="126" velocity="12.7" lower="-0.8726646259971648" upper="0.3490658503988659" />
    </joint>
    <link name="left_foot_virtual" />
    <joint name="left_ankle_X" type="revolute">
        <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0" />
        <axis xyz="-1.0 0.0 0.0" />
        <parent link="left_foot_virtual" />
        <child link="left_foot" />
        <limit effort="20" velocity="2.0" lower="-0.2617993877991494" upper="0.6108652381980153" />
    </joint>
    <link name="left_foot">
        <inertial>
            <mass value="0.9" />
            <origin xyz="0.068 -0.005000000000000006 -0.027" rpy="1.5707963267948963 -0.0 0.0" />
            <inertia ixx="0.00081" ixy="0.00048" ixz="-0.00018" iyy="0.00385" iyz="0.0" izz="0.00364" />
        </inertial>
        <visual>
            <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948963 -0.0 0.0" />
            <geometry>
		        <mesh filename="package://example-robot-data/robots/human_description/meshes/foot_mesh.STL" scale="0.0067 0.0067 0.0067" />
                
            </geometry>
            <material name="body_color_L" />
        </visual>
    </link>
    <joint name="middle_lumbar_Z" type="fixed">
        <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0" />
        <parent link="middle_pelvis" />
        <child link="middle_abdomen_virtual" />
        </joint>
    <link name="middle_abdomen_virtual" />
    <joint name="middle_lumbar_X" type="fixed">
        <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0" />
        <parent link="middle_abdomen_virtual" />
        <child link="middle_abdomen" />
        </joint>
    <link name="middle_abdomen">
        <inertial>
            <mass value="12.25" />
            <origin xyz="-0.008 2.2204460492503132e-17 0.1" rpy="1.5707963267948963 -0.0 0.0" />
            <inertia ixx="0.04427" ixy="0.01968" ixz="-0.0" iyy="0.03796" iyz="-0.0" izz="0.04761" />
        </inertial>
        <visual>
            <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948963 -0.0 0.0" />
            <geometry>
		        <mesh filename="package://example-robot-data/robots/human_description/meshes/abdomen_mesh.STL" scale="0.0074 0.0074 0.0074" />
                
            </geometry>
            <material name="body_color" />
        </visual>
    </link>
    <joint name="middle_thoracic_Z" type="fixed">
        <origin xyz="0.0 4.951594689828198e-17 0.223" rpy="0.0 -0.0 0.0" />
        <parent link="middle_abdomen" />
        <child link="middle_thorax_virtual" />
        </joint>
    <link name="middle_thorax_virtual" />
    <joint name="middle_thoracic_X" type="fixed">
        <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0" />
        <parent link="middle_thorax_virtual" />
        <child link="middle_thorax_virtual_2" />
        </joint>
    <link name="middle_thorax_virtual_2" />
    <joint name="middle_thoracic_Y" type="fixed">
        <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0" />
        <parent link="middle_thorax_virtual_2" />
        <child link="middle_thorax" />
        </joint>
    <link name="middle_thorax">
        <inertial>
            <mass value="11.97" />
            <origin xyz="-0.009 2.8199664825478977e-17 0.127" rpy="1.5707963267948963 -0.0 0.0" />
            <inertia ixx="0.05463" ixy="0.02428" ixz="-0.0" iyy="0.04683" iyz="-0.0" izz="0.05875" />
        </inertial>
        <visual>
	    
	    <origin xyz="0.0 -7.984723993104125e-17 -0.3596" rpy="1.5707963267948963 -0.0 0.0" />
            <geometry>
		        
		        <mesh filename="package://example-robot-data/robots/human_description/meshes/torso_mesh.STL" scale="0.005783 0.009093 0.005783" />
            </geometry>
            <material name="body_color" />
        </visual>
    </link>
    <joint name="middle_cervical_Z" type="fixed">
        <origin xyz="0.0 5.551115123125783e-17 0.25" rpy="0.0 -0.0 0.0" />
        <parent link="middle_thorax" />
        <child link="middle_head_virtual" />
        </joint>
    <link name="middle_head_virtual" />
    <joint name="middle_cervical_X" type="fixed">
        <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0" />
        <parent link="middle_head_virtual" />
        <child link="middle_head_virtual_2" />
        </joint>
    <link name="middle_head_virtual_2" />
    <joint name="middle_cervical_Y" type="fixed">
        <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0" />
        <parent link="middle_head_virtual_2" />
        <child link="middle_head" />
        </joint>
    <link name="middle_head">
        <inertial>
            <mass value="5.03" />
            <origin xyz="-0.015 2.90878432451791e-17 0.131" rpy="1.5707963267948963 -0.0 0.0" />
            <inertia ixx="0.02688" ixy="-0.00227" ixz="-0.0" iyy="0.01748" iyz="0.0" izz="0.03046" />
        </inertial>
        <visual>
	        <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948963 -0.0 0.0" />
            <geometry>
		        <mesh filename="package://example-robot-data/robots/human_description/meshes/head_mesh.STL" scale="0.0056 0.0056 0.0056" />
            </geometry>
            <material name="body_color" />
        </visual>
        <visual>
	     <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948963 -0.0 0.0" />
            <geometry>
		        <mesh filename="package://example-robot-data/robots/human_description/meshes/neck_mesh.STL" scale="0.005 0.005 0.005" />
            </geometry>
            <material name="body_color" />
        </visual>
    </link>
    <joint name="left_clavicle_joint_X" type="fixed">
        <origin xyz="0.0 3.907985046680551e-17 0.176" rpy="0.0 -0.0 0.0" />
        <parent link="middle_thorax" />
        <child link="left_clavicle" />
        </joint>
    <link name="left_clavicle">
        <inertial>
            <mass value="0.15600" />
            <origin xyz="-0.011096 -0.05417 0.006370000000000012" rpy="1.5707963267948963 -0.0 0.0" />
            <inertia ixx="0.000244475910987392" ixy="-3.13116477521894e-06" ixz="-6.28348311160782e-05" iyy="0.000259091764354603" iyz="4.16006826280581e-05" izz="5.52984590300221e-05" />
        </inertial>
    </link>
    <joint name="left_shoulder_Z" type="revolute">
        <origin xyz="0.008 0.20999999999999996 -0.07500000000000004" rpy="0.0 -0.0 0.0" />
        <axis xyz="0.0 -1.0 2.220446049250313e-16" />
        <parent link="left_clavicle" />
        <child link="left_upperarm_virtual" />
        <limit effort="92" velocity="17.6" lower="-1.0471975511965976" upper="3.141592653589793" />
    </joint>
    <link name="left_upperarm_virtual" />
    <joint name="left_shoulder_X" type="fixed">
        <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0" />
        <parent link="left_upperarm_virtual" />
        <child link="left_upperarm_virtual_2" />
        </joint>
    <link name="left_upperarm_virtual_2" />
    <joint name="left_shoulder_Y" type="fixed">
        <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0" />
        <parent link="left_upperarm_virtual_2" />
        <child link="left_upperarm" />
        </joint>
    <link name="left_upperarm">
        <inertial>
            <mass value="1.8" />
            <origin xyz="0.005 0.006999999999999972 -0.125" rpy="1.5707963267948963 -0.0 0.0" />
            <inertia ixx="0.01314" ixy="0.00049" ixz="0.00034" iyy="0.00268" iyz="0.00005" izz="0.014" />
        </inertial>
        <visual>
	         <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948963 -0.0 0.0" />
            <geometry>
		        <mesh filename="package://example-robot-data/robots/human_description/meshes/shoulder_mesh.STL" scale="0.0039 0.0039 0.0039" />
            </geometry>
            <material name="body_color_L" />
        </visual>
        <visual>
            <origin xyz="0.0 1.1102230246251566e-17 0.05" rpy="1.5707963267948963 -0.0 0.0" />
            <geometry>
                <mesh filename="package://example-robot-data/robots/human_description/meshes/upperarm_mesh.STL" scale="0.0063 0.006 0.0069" />
            </geometry>
            <material name="body_color_L" />
        </visual>
    </link>
    <joint name="left_elbow_Z" type="fixed">
        <origin xyz="0.0 -6.128431095930865e-17 -0.276" rpy="-1.425032813438246e-17 -0.34906585039886584 8.081762687210998e-17" />
        <parent link="left_upperarm" />
        <child link="left_lowerarm_virtual" />
        </joint>
    <link name="left_lowerarm_virtual" />
    <joint name="left_elbow_Y" type="fixed">
        <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0" />
        <parent link="left_lowerarm_virtual" />
        <child link="left_lowerarm" />
        </joint>
    <link name="left_lowerarm">
        <inertial>
            <mass value="1.28" />
            <origin xyz="0.003 -0.004000000000000027 -0.12" rpy="1.5707963267948963 -0.0 0.0" />
            <inertia ixx="0.00825" ixy="0.00009" ixz="0.00004" iyy="0.00127" iyz="-0.00067" izz="0.00767" />
        </inertial>
        <visual>
            <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948963 -0.0 0.0" />
            <geometry>
                <mesh filename="package://example-robot-data/robots/human_description/meshes/lowerarm_mesh.STL" scale="0.0064 0.0064 0.0064" />
            </geometry>
            <material name="body_color_L" />
        </visual>
        <visual>
	        <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948963 -0.0 0.0" />
            <geometry>
		        <mesh filename="package://example-robot-data/robots/human_description/meshes/elbow_mesh.STL" scale="0.0055 0.0055 0.0055" />
            </geometry>
            <material name="body_color_L" />
        </visual>
    </link>
    <joint name="left_wrist_Z" type="fixed">
        <origin xyz="0.0 -6.372680161348398e-17 -0.287" rpy="0.0 -0.0 0.0" />
        <parent link="left_lowerarm" />
        <child link="left_hand_virtual" />
        </joint>
    <link name="left_hand_virtual" />
    <joint name="left_wrist_X" type="fixed">
        <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0" />
        <parent link="left_hand_virtual" />
        <child link="left_hand" />
        </joint>
    <link name="left_hand">
        <inertial>
            <mass value="0.45" />
            <origin xyz="0.015 -0.014000000000000035 -0.153" rpy="1.5707963267948963 -0.0 0.0" />
            <inertia ixx="0.00558" ixy="0.00073" ixz="0.00034" iyy="0.00216" iyz="-0.0006" izz="0.0047" />
        </inertial>
        <visual>
            <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948963 -0.0 0.0" />
            <geometry>
		        <mesh filename="package://example-robot-data/robots/human_description/meshes/hand_mesh.STL" scale="0.0061 0.0061 0.0061" />
                
            </geometry>
            <material name="body_color_L" />
        </visual>
    </link>
    <joint name="right_clavicle_joint_X" type="fixed">
        <origin xyz="0.0 3.907985046680551e-17 0.176" rpy="0.0 -0.0 0.0" />
        <parent link="middle_thorax" />
        <child link="right_clavicle" />
        </joint>
    <link name="right_clavicle">
        <inertial>
            <mass value="0.15600" />
            <origin xyz="-0.011096 0.05417 0.006369999999999988" rpy="1.5707963267948963 -0.0 0.0" />
            <inertia ixx="0.000244475910987392" ixy="-3.13116477521894e-06" ixz="6.28348311160782e-05" iyy="0.000259091764354603" iyz="-4.16006826280581e-05" izz="5.52984590300221e-05" />
        </inertial></link>
    <joint name="right_shoulder_Z" type="revolute">
        <origin xyz="0.008 -0.21000000000000002 -0.07499999999999996" rpy="0.0 -0.0 0.0" />
        <axis xyz="0.0 -1.0 2.220446049250313e-16" />
        <parent link="right_clavicle" />
        <child link="right_upperarm_virtual" />
        <limit effort="92" velocity="17.6" lower="-1.0471975511965976" upper="3.141592653589793" />
    </joint>
    <link name="right_upperarm_virtual" />
    <joint name="right_shoulder_X" type="fixed">
        <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0" />
        <parent link="right_upperarm_virtual" />
        <child link="right_upperarm_virtual_2" />
        </joint>
    <link name="right_upperarm_virtual_2" />
    <joint name="right_shoulder_Y" type="fixed">
        <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0" />
        <parent link="right_upperarm_virtual_2" />
        <child link="right_upperarm" />
        </joint>
    <link name="right_upperarm">
        <inertial>
            <mass value="1.8" />
            <origin xyz="0.005 -0.007000000000000028 -0.125" rpy="1.5707963267948963 -0.0 0.0" />
            <inertia ixx="0.01314" ixy="0.00049" ixz="-0.00034" iyy="0.00268" iyz="-5e-05" izz="0.014" />
        </inertial><visual>
	        <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948963 -0.0 0.0" />
            <geometry>
		        <mesh filename="package://example-robot-data/robots/human_description/meshes/shoulder_mesh.STL" scale="0.0039 0.0039 0.0039" />
            </geometry>
            <material name="body_color_R" />
        </visual>
        <visual>
            <origin xyz="0.0 1.1102230246251566e-17 0.05" rpy="1.5707963267948963 -0.0 0.0" />
            <geometry>
                <mesh filename="package://example-robot-data/robots/human_description/meshes/upperarm_mesh.STL" scale="0.0063 0.006 0.0069" />
            </geometry>
            <material name="body_color_R" />
        </visual>
    </link>
    <joint name="right_elbow_Z" type="fixed">
        <origin xyz="0.0 -6.128431095930865e-17 -0.276" rpy="-1.425032813438246e-17 -0.34906585039886584 8.081762687210998e-17" />
        <parent link="right_upperarm" />
        <child link="right_lowerarm_virtual" />
        </joint>
    <link name="right_lowerarm_virtual" />
    <joint name="right_elbow_Y" type="fixed">
        <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0" />
        <parent link="right_lowerarm_virtual" />
        <child link="right_lowerarm" />
        </joint>
    <link name="right_lowerarm">
        <inertial>
            <mass value="1.28" />
            <origin xyz="0.003 0.003999999999999973 -0.12" rpy="1.5707963267948963 -0.0 0.0" />
            <inertia ixx="0.00825" ixy="0.00009" ixz="-4e-05" iyy="0.00127" iyz="0.00067" izz="0.00767" />
        </inertial><visual>
            <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948963 -0.0 0.0" />
            <geometry>
                <mesh filename="package://example-robot-data/robots/human_description/meshes/lowerarm_mesh.STL" scale="0.0064 0.0064 0.0064" />
            </geometry>
            <material name="body_color_R" />
        </visual>
        <visual>
	        <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948963 -0.0 0.0" />
            <geometry>
		        <mesh filename="package://example-robot-data/robots/human_description/meshes/elbow_mesh.STL" scale="0.0055 0.0055 0.0055" />
            </geometry>
            <material name="body_color_R" />
        </visual>
    </link>
    <joint name="right_wrist_Z" type="fixed">
        <origin xyz="0.0 -6.372680161348398e-17 -0.287" rpy="0.0 -0.0 0.0" />
        <parent link="right_lowerarm" />
        <child link="right_hand_virtual" />
        </joint>
    <link name="right_hand_virtual" />
    <joint name="right_wrist_X" type="fixed">
        <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0" />
        <parent link="right_hand_virtual" />
        <child link="right_hand" />
        </joint>
    <link name="right_hand">
        <inertial>
            <mass value="0.45" />
            <origin xyz="0.015 0.013999999999999966 -0.153" rpy="1.5707963267948963 -0.0 0.0" />
            <inertia ixx="0.00558" ixy="0.00073" ixz="-0.00034" iyy="0.00216" iyz="0.0006" izz="0.0047" />
        </inertial><visual>
            <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948963 -0.0 0.0" />
            <geometry>
		        <mesh filename="package://example-robot-data/robots/human_description/meshes/hand_mesh.STL" scale="0.0061 0.0061 0.0061" />
                
            </geometry>
            <material name="body_color_R" />
        </visual>
    </link>
    <joint name="right_hip_Z" type="revolute">
        <origin xyz="0.023 -0.08200000000000003 -0.09999999999999999" rpy="0.0 -0.0 0.0" />
        <axis xyz="0.0 -1.0 2.220446049250313e-16" />
        <parent link="middle_pelvis" />
        <child link="right_upperleg_virtual" />
        <limit effort="185" velocity="12.0" lower="-0.5235987755982988" upper="2.0943951023931953" />
    </joint>
    <link name="right_upperleg_virtual" />
    <joint name="right_hip_X" type="revolute">
        <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0" />
        <axis xyz="-1.0 0.0 0.0" />
        <parent link="right_upperleg_virtual" />
        <child link="right_upperleg_virtual_2" />
        <limit effort="120" velocity="6.0" lower="-0.5235987755982988" upper="0.7853981633974483" />
    </joint>
    <link name="right_upperleg_virtual_2" />
    <joint name="right_hip_Y" type="revolute">
        <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0" />
        <axis xyz="0.0 2.220446049250313e-16 1.0" />
        <parent link="right_upperleg_virtual_2" />
        <child link="right_upperleg" />
        <limit effort="60" velocity="6.0" lower="-0.7853981633974483" upper="0.7853981633974483" />
    </joint>
    <link name="right_upperleg">
        <inertial>
            <mass value="9.22" />
            <origin xyz="-0.018 0.013999999999999959 -0.188" rpy="1.5707963267948963 -0.0 0.0" />
            <inertia ixx="0.1497" ixy="0.00872" ixz="0.00071" iyy="0.04005" iyz="0.00872" izz="0.1602" />
        </inertial><visual>
            <origin xyz="0.0 -1.1102230246251566e-17 -0.05" rpy="1.5707963267948963 -0.0 0.0" />
            <geometry>
                <mesh filename="package://example-robot-data/robots/human_description/meshes/upperleg_mesh.STL" scale="0.0062 0.0064 0.0069" />
            </geometry>
            <material name="body_color_R" />
        </visual>
    </link>
    <joint name="right_knee_Z" type="revolute">
        <origin xyz="0.0 -9.747758156208874e-17 -0.439" rpy="0.0 -0.0 0.0" />
        <axis xyz="0.0 1.0 -2.220446049250313e-16" />
        <parent link="right_upperleg" />
        <child link="right_lowerleg" />
        <limit effort="130" velocity="18.6" lower="0.0" upper="2.356194490192345" />
    </joint>
    <link name="right_lowerleg">
        <inertial>
            <mass value="3.6" />
            <origin xyz="-0.021 0.0029999999999999597 -0.181" rpy="1.5707963267948963 -0.0 0.0" />
            <inertia ixx="0.05471" ixy="0.00112" ixz="-0.00028" iyy="0.00698" iyz="-0.00174" izz="0.05471" />
        </inertial><visual>
            <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948963 -0.0 0.0" />
            <geometry>
                <mesh filename="package://example-robot-data/robots/human_description/meshes/lowerleg_mesh.STL" scale="0.0063 0.0066 0.007" />
            </geometry>
            <material name="body_color_R" />
        </visual>
        <visual>
            <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948963 -0.0 0.0" />
            <geometry>
                <mesh filename="package://example-robot-data/robots/human_description/meshes/knee_mesh.STL" scale="0.0056 0.0056 0.0056" />
            </geometry>
            <material name="body_color_R" />
        </visual>
    </link>
    <joint name="right_ankle_Z" type="revolute">
        <origin xyz="0.0 -9.769962616701378e-17 -0.44" rpy="0.0 -0.0 0.0" />
        <axis xyz="0.0 -1.0 2.220446049250313e-16" />
        <parent link="right_lowerleg" />
        <child link="right_foot_virtual" />
        <limit effort="126" velocity="12.7" lower="-0.8726646259971648" upper="0.3490658503988659" />
    </joint>
    <link name="right_foot_virtual" />
    <joint name="right_ankle_X" type="revolute">
        <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0" />
        <axis xyz="1.0 0.0 0.0" />
        <parent link="right_foot_virtual" />
        <child link="right_foot" />
        <limit effort="20" velocity="6.0" lower="-0.2617993877991494" upper="0.6108652381980153" />
    </joint>
    <link name="right_foot">
        <inertial>
            <mass value="0.9" />
            <origin xyz="0.068 0.004999999999999994 -0.027" rpy="1.5707963267948963 -0.0 0.0" />
            <inertia ixx="0.00081" ixy="0.00048" ixz="0.00018" iyy="0.00385" iyz="-0.0" izz="0.00364" />
        </inertial><visual>
            <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948963 -0.0 0.0" />
            <geometry>
		        <mesh filename="package://example-robot-data/robots/human_description/meshes/foot_mesh.STL" scale="0.0067 0.0067 0.0067" />
                
            </geometry>
            <material name="body_color_R" />
        </visual>
    </link>
<link name="left_heel" /><joint name="left_heel_joint" type="fixed"><origin xyz="-0.045 -1.6986412276764895e-17 -0.0765" rpy="0.0 -0.0 0.0" /><parent link="left_foot" /><child link="left_heel" /></joint><link name="left_toe" /><joint name="left_toe_joint" type="fixed"><origin xyz="0.15 -1.6986412276764895e-17 -0.0765" rpy="0.0 -0.0 0.0" /><parent link="left_foot" /><child link="left_toe" /></joint><link name="right_heel" /><joint name="right_heel_joint" type="fixed"><origin xyz="-0.045 -1.6986412276764895e-17 -0.0765" rpy="0.0 -0.0 0.0" /><parent link="right_foot" /><child link="right_heel" /></joint><link name="right_toe" /><joint name="right_toe_joint" type="fixed"><origin xyz="0.15 -1.6986412276764895e-17 -0.0765" rpy="0.0 -0.0 0.0" /><parent link="right_foot" /><child link="right_toe" /></joint></robot>
