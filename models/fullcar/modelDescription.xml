<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="FullCar"
  guid="{36a849ce-492f-4afa-8690-c60b6e16bd7c}"
  description="Full car on a four-poster rig: body heave z, pitch th (nose up positive) and roll ph (left side up positive), four unsprung masses, a cubic spring and a damper per corner (front and rear coefficients), tyres on fixed pads; four actuators push the body up at the suspension mounts (F_fl, F_fr, F_rl, F_rr). SI units throughout (m, rad, N, kg, s). All states are deviations from the static equilibrium (gravity and the static loads, balanced at rest by Fs(y_start), are not in the equations), so a zero drive keeps the car at rest at the operating point. Corner c (fl, fr, rl, rr) has levers x_c = +a (front) or -b (rear) and l_c = +track/2 (left) or -track/2 (right); its suspension displacement y_c = y_start + z + x_c th + l_c ph - zw_c (the sensor, compression negative; z body heave at the CG and zw_c wheel height, up positive), its spring Fs(y) = c3 y^3 + c2 y^2 + c1 y (its axle's c1_front.. or c1_rear..; the tangent at y_start when linear=true) and its force on the body S_c = -(Fs(y_c) - Fs(y_start)) - d_c dy_c/dt. Equations: m_body zdd = sum(S_c + F_c); I_pitch thdd = sum x_c (S_c + F_c); I_roll phdd = sum l_c (S_c + F_c); m_wheel zwdd_c = -S_c - k_tyre zw_c - c_tyre zwd_c. Outputs a_body = zdd, pitch = th, roll = ph. Fixed-step RK4, nSubSteps per communication step. Linearized modes at the start values: front- and rear-axle bounce (heave and pitch coupled) 1.71 and 1.76 Hz, roll 2.04 Hz (damping ratios 0.27, 0.29, 0.32), four wheel-hop modes 10.64-11.05 Hz (damping ratios 0.42-0.48)."
  generationTool="dfid-fmi (hand-written C)"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation modelIdentifier="FullCar" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"/>

  <UnitDefinitions>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
    <Unit name="N/m"><BaseUnit kg="1" s="-2"/></Unit>
    <Unit name="N/m2"><BaseUnit kg="1" m="-1" s="-2"/></Unit>
    <Unit name="N/m3"><BaseUnit kg="1" m="-2" s="-2"/></Unit>
    <Unit name="N.s/m"><BaseUnit kg="1" s="-1"/></Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logStatusError" description="Error messages"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="25" stepSize="0.001"/>

  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="F_fl" valueReference="1" causality="input" variability="continuous"
      description="Actuator force on the body at the front left suspension mount (up)">
      <Real unit="N" start="0"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="F_fr" valueReference="2" causality="input" variability="continuous"
      description="Actuator force on the body at the front right suspension mount (up)">
      <Real unit="N" start="0"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="F_rl" valueReference="3" causality="input" variability="continuous"
      description="Actuator force on the body at the rear left suspension mount (up)">
      <Real unit="N" start="0"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="F_rr" valueReference="4" causality="input" variability="continuous"
      description="Actuator force on the body at the rear right suspension mount (up)">
      <Real unit="N" start="0"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="y_fl" valueReference="5" causality="output" variability="continuous" initial="calculated"
      description="Front left suspension displacement (y_start at rest; compression negative)">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="y_fr" valueReference="6" causality="output" variability="continuous" initial="calculated"
      description="Front right suspension displacement (y_start at rest; compression negative)">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="y_rl" valueReference="7" causality="output" variability="continuous" initial="calculated"
      description="Rear left suspension displacement (y_start at rest; compression negative)">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="y_rr" valueReference="8" causality="output" variability="continuous" initial="calculated"
      description="Rear right suspension displacement (y_start at rest; compression negative)">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- index 9 -->
    <ScalarVariable name="a_body" valueReference="9" causality="output" variability="continuous" initial="calculated"
      description="Body heave acceleration at the centre of gravity (feedthrough from the forces)">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <!-- index 10 -->
    <ScalarVariable name="pitch" valueReference="10" causality="output" variability="continuous" initial="calculated"
      description="Body pitch angle, nose up positive">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 11 -->
    <ScalarVariable name="roll" valueReference="11" causality="output" variability="continuous" initial="calculated"
      description="Body roll angle, left side up (right side down) positive">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 12 -->
    <ScalarVariable name="m_body" valueReference="12" causality="parameter" variability="fixed" initial="exact"
      description="Sprung mass (the body)">
      <Real unit="kg" start="1300"/>
    </ScalarVariable>
    <!-- index 13 -->
    <ScalarVariable name="I_pitch" valueReference="13" causality="parameter" variability="fixed" initial="exact"
      description="Pitch inertia of the body about its centre of gravity">
      <Real unit="kg.m2" start="1900"/>
    </ScalarVariable>
    <!-- index 14 -->
    <ScalarVariable name="I_roll" valueReference="14" causality="parameter" variability="fixed" initial="exact"
      description="Roll inertia of the body about its centre of gravity">
      <Real unit="kg.m2" start="550"/>
    </ScalarVariable>
    <!-- index 15 -->
    <ScalarVariable name="a" valueReference="15" causality="parameter" variability="fixed" initial="exact"
      description="Centre of gravity to front axle">
      <Real unit="m" start="1.1"/>
    </ScalarVariable>
    <!-- index 16 -->
    <ScalarVariable name="b" valueReference="16" causality="parameter" variability="fixed" initial="exact"
      description="Centre of gravity to rear axle">
      <Real unit="m" start="1.3"/>
    </ScalarVariable>
    <!-- index 17 -->
    <ScalarVariable name="track" valueReference="17" causality="parameter" variability="fixed" initial="exact"
      description="Track width: left to right suspension mount (the CG is midway)">
      <Real unit="m" start="1.5"/>
    </ScalarVariable>
    <!-- index 18 -->
    <ScalarVariable name="m_wheel" valueReference="18" causality="parameter" variability="fixed" initial="exact"
      description="Each unsprung mass">
      <Real unit="kg" start="50"/>
    </ScalarVariable>
    <!-- index 19 -->
    <ScalarVariable name="c1_front" valueReference="19" causality="parameter" variability="fixed" initial="exact"
      description="Linear coefficient of each front corner spring Fs">
      <Real unit="N/m" start="70000"/>
    </ScalarVariable>
    <!-- index 20 -->
    <ScalarVariable name="c2_front" valueReference="20" causality="parameter" variability="fixed" initial="exact"
      description="Quadratic coefficient of each front corner spring Fs">
      <Real unit="N/m2" start="900000"/>
    </ScalarVariable>
    <!-- index 21 -->
    <ScalarVariable name="c3_front" valueReference="21" causality="parameter" variability="fixed" initial="exact"
      description="Cubic coefficient of each front corner spring Fs">
      <Real unit="N/m3" start="9000000"/>
    </ScalarVariable>
    <!-- index 22 -->
    <ScalarVariable name="c1_rear" valueReference="22" causality="parameter" variability="fixed" initial="exact"
      description="Linear coefficient of each rear corner spring Fs">
      <Real unit="N/m" start="60000"/>
    </ScalarVariable>
    <!-- index 23 -->
    <ScalarVariable name="c2_rear" valueReference="23" causality="parameter" variability="fixed" initial="exact"
      description="Quadratic coefficient of each rear corner spring Fs">
      <Real unit="N/m2" start="750000"/>
    </ScalarVariable>
    <!-- index 24 -->
    <ScalarVariable name="c3_rear" valueReference="24" causality="parameter" variability="fixed" initial="exact"
      description="Cubic coefficient of each rear corner spring Fs">
      <Real unit="N/m3" start="7500000"/>
    </ScalarVariable>
    <!-- index 25 -->
    <ScalarVariable name="d_front" valueReference="25" causality="parameter" variability="tunable" initial="exact"
      description="Damper of each front corner">
      <Real unit="N.s/m" start="3000"/>
    </ScalarVariable>
    <!-- index 26 -->
    <ScalarVariable name="d_rear" valueReference="26" causality="parameter" variability="tunable" initial="exact"
      description="Damper of each rear corner">
      <Real unit="N.s/m" start="2700"/>
    </ScalarVariable>
    <!-- index 27 -->
    <ScalarVariable name="k_tyre" valueReference="27" causality="parameter" variability="fixed" initial="exact"
      description="Tyre stiffness, each corner (tyres stand on fixed pads)">
      <Real unit="N/m" start="200000"/>
    </ScalarVariable>
    <!-- index 28 -->
    <ScalarVariable name="c_tyre" valueReference="28" causality="parameter" variability="tunable" initial="exact"
      description="Tyre damping, each corner">
      <Real unit="N.s/m" start="100"/>
    </ScalarVariable>
    <!-- index 29 -->
    <ScalarVariable name="y_start" valueReference="29" causality="parameter" variability="fixed" initial="exact"
      description="Static suspension displacement of every corner = operating point (linearization point when linear=true)">
      <Real unit="m" start="-0.05"/>
    </ScalarVariable>
    <!-- index 30 -->
    <ScalarVariable name="nSubSteps" valueReference="30" causality="parameter" variability="fixed" initial="exact"
      description="Fixed-step RK4 sub-steps per communication step (at least 1)">
      <Integer start="2" min="1"/>
    </ScalarVariable>
    <!-- index 31 -->
    <ScalarVariable name="linear" valueReference="31" causality="parameter" variability="fixed" initial="exact"
      description="Replace the corner springs by their tangents at y_start">
      <Boolean start="false"/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies=""/>
      <Unknown index="7" dependencies=""/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="9" dependencies="1 2 3 4" dependenciesKind="dependent dependent dependent dependent"/>
      <Unknown index="10" dependencies=""/>
      <Unknown index="11" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="5"/>
      <Unknown index="6"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
      <Unknown index="11"/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
