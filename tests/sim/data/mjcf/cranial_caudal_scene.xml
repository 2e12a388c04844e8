<mujoco model="cranial_caudal">
  <compiler angle="radian"/>

  <option timestep="0.000357143" integrator="implicitfast">
    <flag warmstart="disable"/>
  </option>

  <statistic extent="1.2" center="0.4 0 0.5"/>

  <visual>
    <global offwidth="1280" offheight="960"/>
  </visual>

  <worldbody>
    <geom name="floor" size="2 2 0.05" type="plane" contype="0" conaffinity="0" rgba="0.85 0.85 0.8 1"/>
    <geom name="stand" size="0.015 0.485" pos="-0.04 0 0.485" quat="0 1 0 0" type="cylinder" contype="0" conaffinity="0" rgba="0.3 0.3 0.35 1"/>
    <light pos="0.3 -1.5 2.5" dir="0 0.514496 -0.857493" diffuse="0.8 0.8 0.8"/>
    <body name="base" pos="0 0 1" quat="0.92388 0 0.382683 0">
      <geom name="base_mount" size="0.04 0.03 0.03" pos="-0.04 0 0" type="box" contype="0" conaffinity="0" rgba="0.3 0.3 0.35 1"/>
      <site name="bush_base" size="0.004" pos="0 0 0.015"/>
      <body name="C18">
        <joint name="C18" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.633" range="-0.436332 0.436332" damping="0.0935" axis="0 -1 0" limited="true"/>
        <geom name="C18_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.926471 0.4 1" mass="0.0284"/>
        <site name="bush_C18" size="0.003" pos="0.025 0 0.015"/>
        <body name="C17" pos="0.05 0 0">
          <joint name="C17" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.633" range="-0.436332 0.436332" damping="0.0935" axis="0 -1 0" limited="true"/>
          <geom name="C17_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.902941 0.4 1" mass="0.0284"/>
          <site name="bush_C17" size="0.003" pos="0.025 0 0.015"/>
          <body name="C16" pos="0.05 0 0">
            <joint name="C16" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.633" range="-0.436332 0.436332" damping="0.0935" axis="0 -1 0" limited="true"/>
            <geom name="C16_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.879412 0.4 1" mass="0.0284"/>
            <site name="bush_C16" size="0.003" pos="0.025 0 0.015"/>
            <body name="C15" pos="0.05 0 0">
              <joint name="C15" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.633" range="-0.436332 0.436332" damping="0.0935" axis="0 -1 0" limited="true"/>
              <geom name="C15_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.855882 0.4 1" mass="0.0284"/>
              <site name="bush_C15" size="0.003" pos="0.025 0 0.015"/>
              <body name="C14" pos="0.05 0 0">
                <joint name="C14" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.633" range="-0.436332 0.436332" damping="0.0935" axis="0 -1 0" limited="true"/>
                <geom name="C14_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.832353 0.4 1" mass="0.0284"/>
                <site name="bush_C14" size="0.003" pos="0.025 0 0.015"/>
                <body name="C13" pos="0.05 0 0">
                  <joint name="C13" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.633" range="-0.436332 0.436332" damping="0.0935" axis="0 -1 0" limited="true"/>
                  <geom name="C13_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.808824 0.4 1" mass="0.0284"/>
                  <site name="bush_C13" size="0.003" pos="0.025 0 0.015"/>
                  <body name="C12" pos="0.05 0 0">
                    <joint name="C12" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.633" range="-0.436332 0.436332" damping="0.0935" axis="0 -1 0" limited="true"/>
                    <geom name="C12_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.785294 0.4 1" mass="0.0284"/>
                    <site name="bush_C12" size="0.003" pos="0.025 0 0.015"/>
                    <body name="C11" pos="0.05 0 0">
                      <joint name="C11" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.633" range="-0.436332 0.436332" damping="0.0935" axis="0 -1 0" limited="true"/>
                      <geom name="C11_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.761765 0.4 1" mass="0.0284"/>
                      <site name="bush_C11" size="0.003" pos="0.025 0 0.015"/>
                      <body name="C10" pos="0.05 0 0">
                        <joint name="C10" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.633" range="-0.436332 0.436332" damping="0.0935" axis="0 -1 0" limited="true"/>
                        <geom name="C10_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.738235 0.4 1" mass="0.0284"/>
                        <site name="bush_C10" size="0.003" pos="0.025 0 0.015"/>
                        <body name="C9" pos="0.05 0 0">
                          <joint name="C9" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.633" range="-0.436332 0.436332" damping="0.0935" axis="0 -1 0" limited="true"/>
                          <geom name="C9_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.714706 0.4 1" mass="0.0284"/>
                          <site name="bush_C9" size="0.003" pos="0.025 0 0.015"/>
                          <body name="C8" pos="0.05 0 0">
                            <joint name="C8" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.633" range="-0.436332 0.436332" damping="0.0935" axis="0 -1 0" limited="true"/>
                            <geom name="C8_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.691176 0.4 1" mass="0.0284"/>
                            <site name="bush_C8" size="0.003" pos="0.025 0 0.015"/>
                            <body name="C7" pos="0.05 0 0">
                              <joint name="C7" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.633" range="-0.436332 0.436332" damping="0.0935" axis="0 -1 0" limited="true"/>
                              <geom name="C7_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.667647 0.4 1" mass="0.0284"/>
                              <site name="bush_C7" size="0.003" pos="0.025 0 0.015"/>
                              <body name="C6" pos="0.05 0 0">
                                <joint name="C6" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.633" range="-0.436332 0.436332" damping="0.0935" axis="0 -1 0" limited="true"/>
                                <geom name="C6_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.644118 0.4 1" mass="0.0284"/>
                                <site name="bush_C6" size="0.003" pos="0.025 0 0.015"/>
                                <body name="C5" pos="0.05 0 0">
                                  <joint name="C5" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.3165" range="-0.436332 0.436332" damping="0.04675" axis="0 -1 0" limited="true"/>
                                  <geom name="C5_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.620588 0.4 1" mass="0.0284"/>
                                  <site name="bush_C5" size="0.003" pos="0.025 0 0.015"/>
                                  <body name="C4" pos="0.05 0 0">
                                    <joint name="C4" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.3165" range="-0.436332 0.436332" damping="0.04675" axis="0 -1 0" limited="true"/>
                                    <geom name="C4_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.597059 0.4 1" mass="0.0284"/>
                                    <site name="bush_C4" size="0.003" pos="0.025 0 0.015"/>
                                    <body name="C3" pos="0.05 0 0">
                                      <joint name="C3" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.3165" range="-0.436332 0.436332" damping="0.04675" axis="0 -1 0" limited="true"/>
                                      <geom name="C3_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.573529 0.4 1" mass="0.0284"/>
                                      <site name="bush_C3" size="0.003" pos="0.025 0 0.015"/>
                                      <body name="C2" pos="0.05 0 0">
                                        <joint name="C2" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.3165" range="-0.436332 0.436332" damping="0.04675" axis="0 -1 0" limited="true"/>
                                        <geom name="C2_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.55 0.4 1" mass="0.0284"/>
                                        <site name="bush_C2" size="0.003" pos="0.025 0 0.015"/>
                                        <body name="head" pos="0.05 0 0" quat="0.965926 0 0.258819 0">
                                          <geom name="skull" size="0.0168 0.04" pos="0.04 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.95 0.8 0.5 1" mass="0.033"/>
                                          <geom name="beak" size="0.006 0.03" pos="0.11 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.6 0.2 1" mass="0.002"/>
                                          <geom name="beak_tip" size="0.006" pos="0.14 0 0" contype="0" conaffinity="0" rgba="0.8 0.2 0.1 1" mass="0.002"/>
                                          <site name="beak_tip" size="0.003" pos="0.14 0 0"/>
                                        </body>
                                      </body>
                                    </body>
                                  </body>
                                </body>
                              </body>
                            </body>
                          </body>
                        </body>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
    <body name="spool" pos="-0.0893934 0 1.01061">
      <joint name="spool" type="slide" axis="-1 0 0"/>
      <geom name="spool" size="0.01 0.01 0.01" type="box" contype="0" conaffinity="0" rgba="0.2 0.2 0.8 1" mass="0.05"/>
      <site name="spool" size="0.004"/>
    </body>
    <body name="plate" pos="0.3 0 0.08">
      <body name="plate_foam">
        <joint name="plate_foam" type="slide" stiffness="2250" springref="6.54e-05" damping="8.89"/>
        <geom name="plate_foam" size="0.5 0.1 0.004" pos="0 0 -0.044" type="box" contype="0" conaffinity="0" rgba="0.9 0.9 0.6 0.6" mass="0.005"/>
        <body name="plate_skin">
          <joint name="plate_skin" type="slide" stiffness="4500" springref="2.18e-05"/>
          <geom name="plate" size="0.5 0.1 0.04" type="box" contype="0" conaffinity="0" rgba="0.4 0.6 0.8 1" mass="0.01"/>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <pair geom1="beak_tip" geom2="plate" name="beak_plate" friction="0.8 0.8" solref="-2000000 -2828.43" solimp="0.01 0.99 0.002"/>
  </contact>

  <tendon>
    <spatial name="tendon" limited="true" range="0 0.725" solreflimit="0.004" width="0.002" rgba="0.1 0.3 0.9 1" springlength="0.725">
      <site site="spool"/>
      <site site="bush_base"/>
      <site site="bush_C18"/>
      <site site="bush_C17"/>
      <site site="bush_C16"/>
      <site site="bush_C15"/>
      <site site="bush_C14"/>
      <site site="bush_C13"/>
      <site site="bush_C12"/>
      <site site="bush_C11"/>
      <site site="bush_C10"/>
      <site site="bush_C9"/>
      <site site="bush_C8"/>
      <site site="bush_C7"/>
      <site site="bush_C6"/>
    </spatial>
  </tendon>

  <actuator>
    <general name="motor" joint="spool" input="pos" biastype="affine" gainprm="20000" biasprm="0 -20000 -60"/>
  </actuator>

  <sensor>
    <jointpos joint="C2" name="q_C2"/>
    <jointpos joint="C3" name="q_C3"/>
    <jointpos joint="C4" name="q_C4"/>
    <jointpos joint="C5" name="q_C5"/>
    <jointpos joint="C6" name="q_C6"/>
    <jointpos joint="C7" name="q_C7"/>
    <jointpos joint="C8" name="q_C8"/>
    <jointpos joint="C9" name="q_C9"/>
    <jointpos joint="C10" name="q_C10"/>
    <jointpos joint="C11" name="q_C11"/>
    <jointpos joint="C12" name="q_C12"/>
    <jointpos joint="C13" name="q_C13"/>
    <jointpos joint="C14" name="q_C14"/>
    <jointpos joint="C15" name="q_C15"/>
    <jointpos joint="C16" name="q_C16"/>
    <jointpos joint="C17" name="q_C17"/>
    <jointpos joint="C18" name="q_C18"/>
    <contact geom1="plate" geom2="beak_tip" data="force" reduce="netforce" name="contact"/>
    <contact geom1="plate" geom2="beak_tip" name="contact_found"/>
    <distance geom1="plate" geom2="beak_tip" name="penetration" cutoff="1"/>

    <tendonpos tendon="tendon" name="tendon_length"/>
    <framepos objtype="site" objname="beak_tip" name="beak_tip"/>
  </sensor>
</mujoco>
