<mujoco model="ligaments">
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
      <site name="lig_C18_a" size="0.002" pos="0 0 0.015"/>
      <site name="lig_anchor_base" size="0.002" pos="-0.02 0 0.015"/>
      <body name="C18">
        <joint name="C18" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.633" range="-0.436332 0.436332" damping="0.0935" axis="0 -1 0" limited="true"/>
        <geom name="C18_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.926471 0.4 1" mass="0.0284"/>
        <site name="bush_C18" size="0.003" pos="0.025 0 0.015"/>
        <site name="lig_C18_b" size="0.002" pos="0.0125 0 0.015"/>
        <site name="lig_C17_a" size="0.002" pos="0.0375 0 0.015"/>
        <body name="C17" pos="0.05 0 0">
          <joint name="C17" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.633" range="-0.436332 0.436332" damping="0.0935" axis="0 -1 0" limited="true"/>
          <geom name="C17_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.902941 0.4 1" mass="0.0284"/>
          <site name="bush_C17" size="0.003" pos="0.025 0 0.015"/>
          <site name="lig_C17_b" size="0.002" pos="0.0125 0 0.015"/>
          <site name="lig_C16_a" size="0.002" pos="0.0375 0 0.015"/>
          <body name="C16" pos="0.05 0 0">
            <joint name="C16" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.633" range="-0.436332 0.436332" damping="0.0935" axis="0 -1 0" limited="true"/>
            <geom name="C16_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.879412 0.4 1" mass="0.0284"/>
            <site name="bush_C16" size="0.003" pos="0.025 0 0.015"/>
            <site name="lig_C16_b" size="0.002" pos="0.0125 0 0.015"/>
            <site name="lig_C15_a" size="0.002" pos="0.0375 0 0.015"/>
            <body name="C15" pos="0.05 0 0">
              <joint name="C15" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.633" range="-0.436332 0.436332" damping="0.0935" axis="0 -1 0" limited="true"/>
              <geom name="C15_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.855882 0.4 1" mass="0.0284"/>
              <site name="bush_C15" size="0.003" pos="0.025 0 0.015"/>
              <site name="lig_C15_b" size="0.002" pos="0.0125 0 0.015"/>
              <site name="lig_C14_a" size="0.002" pos="0.0375 0 0.015"/>
              <body name="C14" pos="0.05 0 0">
                <joint name="C14" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.633" range="-0.436332 0.436332" damping="0.0935" axis="0 -1 0" limited="true"/>
                <geom name="C14_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.832353 0.4 1" mass="0.0284"/>
                <site name="bush_C14" size="0.003" pos="0.025 0 0.015"/>
                <site name="lig_C14_b" size="0.002" pos="0.0125 0 0.015"/>
                <site name="lig_C13_a" size="0.002" pos="0.0375 0 0.015"/>
                <body name="C13" pos="0.05 0 0">
                  <joint name="C13" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.633" range="-0.436332 0.436332" damping="0.0935" axis="0 -1 0" limited="true"/>
                  <geom name="C13_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.808824 0.4 1" mass="0.0284"/>
                  <site name="bush_C13" size="0.003" pos="0.025 0 0.015"/>
                  <site name="lig_C13_b" size="0.002" pos="0.0125 0 0.015"/>
                  <site name="lig_C12_a" size="0.002" pos="0.0375 0 0.015"/>
                  <body name="C12" pos="0.05 0 0">
                    <joint name="C12" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.633" range="-0.436332 0.436332" damping="0.0935" axis="0 -1 0" limited="true"/>
                    <geom name="C12_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.785294 0.4 1" mass="0.0284"/>
                    <site name="bush_C12" size="0.003" pos="0.025 0 0.015"/>
                    <site name="lig_C12_b" size="0.002" pos="0.0125 0 0.015"/>
                    <site name="lig_C11_a" size="0.002" pos="0.0375 0 0.015"/>
                    <body name="C11" pos="0.05 0 0">
                      <joint name="C11" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.633" range="-0.436332 0.436332" damping="0.0935" axis="0 -1 0" limited="true"/>
                      <geom name="C11_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.761765 0.4 1" mass="0.0284"/>
                      <site name="bush_C11" size="0.003" pos="0.025 0 0.015"/>
                      <site name="lig_C11_b" size="0.002" pos="0.0125 0 0.015"/>
                      <site name="lig_C10_a" size="0.002" pos="0.0375 0 0.015"/>
                      <body name="C10" pos="0.05 0 0">
                        <joint name="C10" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.633" range="-0.436332 0.436332" damping="0.0935" axis="0 -1 0" limited="true"/>
                        <geom name="C10_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.738235 0.4 1" mass="0.0284"/>
                        <site name="bush_C10" size="0.003" pos="0.025 0 0.015"/>
                        <site name="lig_C10_b" size="0.002" pos="0.0125 0 0.015"/>
                        <site name="lig_C9_a" size="0.002" pos="0.0375 0 0.015"/>
                        <body name="C9" pos="0.05 0 0">
                          <joint name="C9" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.633" range="-0.436332 0.436332" damping="0.0935" axis="0 -1 0" limited="true"/>
                          <geom name="C9_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.714706 0.4 1" mass="0.0284"/>
                          <site name="bush_C9" size="0.003" pos="0.025 0 0.015"/>
                          <site name="lig_C9_b" size="0.002" pos="0.0125 0 0.015"/>
                          <site name="lig_C8_a" size="0.002" pos="0.0375 0 0.015"/>
                          <body name="C8" pos="0.05 0 0">
                            <joint name="C8" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.633" range="-0.436332 0.436332" damping="0.0935" axis="0 -1 0" limited="true"/>
                            <geom name="C8_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.691176 0.4 1" mass="0.0284"/>
                            <site name="bush_C8" size="0.003" pos="0.025 0 0.015"/>
                            <site name="lig_C8_b" size="0.002" pos="0.0125 0 0.015"/>
                            <site name="lig_C7_a" size="0.002" pos="0.0375 0 0.015"/>
                            <body name="C7" pos="0.05 0 0">
                              <joint name="C7" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.633" range="-0.436332 0.436332" damping="0.0935" axis="0 -1 0" limited="true"/>
                              <geom name="C7_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.667647 0.4 1" mass="0.0284"/>
                              <site name="bush_C7" size="0.003" pos="0.025 0 0.015"/>
                              <site name="lig_C7_b" size="0.002" pos="0.0125 0 0.015"/>
                              <site name="lig_C6_a" size="0.002" pos="0.0375 0 0.015"/>
                              <body name="C6" pos="0.05 0 0">
                                <joint name="C6" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.633" range="-0.436332 0.436332" damping="0.0935" axis="0 -1 0" limited="true"/>
                                <geom name="C6_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.644118 0.4 1" mass="0.0284"/>
                                <site name="bush_C6" size="0.003" pos="0.025 0 0.015"/>
                                <site name="lig_C6_b" size="0.002" pos="0.0125 0 0.015"/>
                                <site name="lig_C5_a" size="0.002" pos="0.0375 0 0.015"/>
                                <body name="C5" pos="0.05 0 0">
                                  <joint name="C5" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.633" range="-0.436332 0.436332" damping="0.0935" axis="0 -1 0" limited="true"/>
                                  <geom name="C5_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.620588 0.4 1" mass="0.0284"/>
                                  <site name="bush_C5" size="0.003" pos="0.025 0 0.015"/>
                                  <site name="lig_C5_b" size="0.002" pos="0.0125 0 0.015"/>
                                  <site name="lig_C4_a" size="0.002" pos="0.0375 0 0.015"/>
                                  <body name="C4" pos="0.05 0 0">
                                    <joint name="C4" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.633" range="-0.436332 0.436332" damping="0.0935" axis="0 -1 0" limited="true"/>
                                    <geom name="C4_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.597059 0.4 1" mass="0.0284"/>
                                    <site name="bush_C4" size="0.003" pos="0.025 0 0.015"/>
                                    <site name="lig_C4_b" size="0.002" pos="0.0125 0 0.015"/>
                                    <site name="lig_C3_a" size="0.002" pos="0.0375 0 0.015"/>
                                    <body name="C3" pos="0.05 0 0">
                                      <joint name="C3" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.633" range="-0.436332 0.436332" damping="0.0935" axis="0 -1 0" limited="true"/>
                                      <geom name="C3_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.573529 0.4 1" mass="0.0284"/>
                                      <site name="bush_C3" size="0.003" pos="0.025 0 0.015"/>
                                      <site name="lig_C3_b" size="0.002" pos="0.0125 0 0.015"/>
                                      <site name="lig_C2_a" size="0.002" pos="0.0375 0 0.015"/>
                                      <body name="C2" pos="0.05 0 0">
                                        <joint name="C2" solreflimit="0.004" solimplimit="0.95 0.99" stiffness="0.633" range="-0.436332 0.436332" damping="0.0935" axis="0 -1 0" limited="true"/>
                                        <geom name="C2_link" size="0.012 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.9 0.55 0.4 1" mass="0.0284"/>
                                        <site name="bush_C2" size="0.003" pos="0.025 0 0.015"/>
                                        <site name="lig_C2_b" size="0.002" pos="0.0125 0 0.015"/>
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
    <spatial name="lig_C2" width="0.0015" stiffness="200" rgba="0.2 0.7 0.3 1" springlength="0 0.0212702">
      <site site="lig_C2_a"/>
      <site site="lig_C2_b"/>
    </spatial>
    <spatial name="lig_C3" width="0.0015" stiffness="240" rgba="0.2 0.7 0.3 1" springlength="0 0.0180573">
      <site site="lig_C3_a"/>
      <site site="lig_C3_b"/>
    </spatial>
    <spatial name="lig_C4" width="0.0015" stiffness="288" rgba="0.2 0.7 0.3 1" springlength="0 0.014879">
      <site site="lig_C4_a"/>
      <site site="lig_C4_b"/>
    </spatial>
    <spatial name="lig_C5" width="0.0015" stiffness="345.6" rgba="0.2 0.7 0.3 1" springlength="0 0.0120029">
      <site site="lig_C5_a"/>
      <site site="lig_C5_b"/>
    </spatial>
    <spatial name="lig_C6" width="0.0015" stiffness="414.72" rgba="0.2 0.7 0.3 1" springlength="0 0.00957494">
      <site site="lig_C6_a"/>
      <site site="lig_C6_b"/>
    </spatial>
    <spatial name="lig_C7" width="0.0015" stiffness="497.664" rgba="0.2 0.7 0.3 1" springlength="0 0.00765757">
      <site site="lig_C7_a"/>
      <site site="lig_C7_b"/>
    </spatial>
    <spatial name="lig_C8" width="0.0015" stiffness="597.197" rgba="0.2 0.7 0.3 1" springlength="0 0.006258">
      <site site="lig_C8_a"/>
      <site site="lig_C8_b"/>
    </spatial>
    <spatial name="lig_C9" width="0.0015" stiffness="716.636" rgba="0.2 0.7 0.3 1" springlength="0 0.00534852">
      <site site="lig_C9_a"/>
      <site site="lig_C9_b"/>
    </spatial>
    <spatial name="lig_C10" width="0.0015" stiffness="859.963" rgba="0.2 0.7 0.3 1" springlength="0 0.004881">
      <site site="lig_C10_a"/>
      <site site="lig_C10_b"/>
    </spatial>
    <spatial name="lig_C11" width="0.0015" stiffness="1031.96" rgba="0.2 0.7 0.3 1" springlength="0 0.00479703">
      <site site="lig_C11_a"/>
      <site site="lig_C11_b"/>
    </spatial>
    <spatial name="lig_C12" width="0.0015" stiffness="1238.35" rgba="0.2 0.7 0.3 1" springlength="0 0.00503477">
      <site site="lig_C12_a"/>
      <site site="lig_C12_b"/>
    </spatial>
    <spatial name="lig_C13" width="0.0015" stiffness="1486.02" rgba="0.2 0.7 0.3 1" springlength="0 0.0055335">
      <site site="lig_C13_a"/>
      <site site="lig_C13_b"/>
    </spatial>
    <spatial name="lig_C14" width="0.0015" stiffness="1783.22" rgba="0.2 0.7 0.3 1" springlength="0 0.00623646">
      <site site="lig_C14_a"/>
      <site site="lig_C14_b"/>
    </spatial>
    <spatial name="lig_C15" width="0.0015" stiffness="2139.86" rgba="0.2 0.7 0.3 1" springlength="0 0.00709239">
      <site site="lig_C15_a"/>
      <site site="lig_C15_b"/>
    </spatial>
    <spatial name="lig_C16" width="0.0015" stiffness="2567.84" rgba="0.2 0.7 0.3 1" springlength="0 0.00805635">
      <site site="lig_C16_a"/>
      <site site="lig_C16_b"/>
    </spatial>
    <spatial name="lig_C17" width="0.0015" stiffness="3081.4" rgba="0.2 0.7 0.3 1" springlength="0 0.00908988">
      <site site="lig_C17_a"/>
      <site site="lig_C17_b"/>
    </spatial>
    <spatial name="lig_C18" width="0.0015" stiffness="3697.69" rgba="0.2 0.7 0.3 1" springlength="0 0.0176608">
      <site site="lig_anchor_base"/>
      <site site="lig_C18_b"/>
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
