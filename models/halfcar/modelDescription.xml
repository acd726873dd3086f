<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="HalfCar"
  guid="{3c9a7d14-2e6b-4f0a-b8d5-91e4c6a27f03}"
  description="Half car on a rig: body heave and pitch, front and rear unsprung masses, a cubic spring and a damper per corner, tyres on fixed pads; two actuators push the body at the suspension mounts. A zero drive keeps it at rest at the operating point."
  generationTool="dfid-fmi (hand-written C)"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation modelIdentifier="HalfCar" canHandleVariableCommunicationStepSize="true"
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
    <ScalarVariable name="F_front" valueReference="1" causality="input" variability="continuous"
      description="Actuator force on the body at the front suspension mount (up)">
      <Real unit="N" start="0"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="F_rear" valueReference="2" causality="input" variability="continuous"
      description="Actuator force on the body at the rear suspension mount (up)">
      <Real unit="N" start="0"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="y_front" valueReference="3" causality="output" variability="continuous" initial="calculated"
      description="Front suspension displacement (y_start at rest; compression negative)">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="y_rear" valueReference="4" causality="output" variability="continuous" initial="calculated"
      description="Rear suspension displacement (y_start at rest; compression negative)">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="a_body" valueReference="5" causality="output" variability="continuous" initial="calculated"
      description="Body heave acceleration at the centre of gravity (feedthrough from the forces)">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="pitch" valueReference="6" causality="output" variability="continuous" initial="calculated"
      description="Body pitch angle, nose up positive">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="m_body" valueReference="7" causality="parameter" variability="fixed" initial="exact"
      description="Sprung mass of the half car">
      <Real unit="kg" start="600"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="I_body" valueReference="8" causality="parameter" variability="fixed" initial="exact"
      description="Pitch inertia">
      <Real unit="kg.m2" start="700"/>
    </ScalarVariable>
    <!-- index 9 -->
    <ScalarVariable name="a" valueReference="9" causality="parameter" variability="fixed" initial="exact"
      description="Centre of gravity to front axle">
      <Real unit="m" start="1.1"/>
    </ScalarVariable>
    <!-- index 10 -->
    <ScalarVariable name="b" valueReference="10" causality="parameter" variability="fixed" initial="exact"
      description="Centre of gravity to rear axle">
      <Real unit="m" start="1.3"/>
    </ScalarVariable>
    <!-- index 11 -->
    <ScalarVariable name="m_wheel" valueReference="11" causality="parameter" variability="fixed" initial="exact"
      description="Each unsprung mass">
      <Real unit="kg" start="40"/>
    </ScalarVariable>
    <!-- index 12 -->
    <ScalarVariable name="c1" valueReference="12" causality="parameter" variability="fixed" initial="exact"
      description="Linear coefficient of each corner spring Fs">
      <Real unit="N/m" start="190000"/>
    </ScalarVariable>
    <!-- index 13 -->
    <ScalarVariable name="c2" valueReference="13" causality="parameter" variability="fixed" initial="exact"
      description="Quadratic coefficient of each corner spring Fs">
      <Real unit="N/m2" start="2400000"/>
    </ScalarVariable>
    <!-- index 14 -->
    <ScalarVariable name="c3" valueReference="14" causality="parameter" variability="fixed" initial="exact"
      description="Cubic coefficient of each corner spring Fs">
      <Real unit="N/m3" start="24000000"/>
    </ScalarVariable>
    <!-- index 15 -->
    <ScalarVariable name="d_front" valueReference="15" causality="parameter" variability="tunable" initial="exact"
      description="Front damper">
      <Real unit="N.s/m" start="5000"/>
    </ScalarVariable>
    <!-- index 16 -->
    <ScalarVariable name="d_rear" valueReference="16" causality="parameter" variability="tunable" initial="exact"
      description="Rear damper">
      <Real unit="N.s/m" start="5000"/>
    </ScalarVariable>
    <!-- index 17 -->
    <ScalarVariable name="k_tyre" valueReference="17" causality="parameter" variability="fixed" initial="exact"
      description="Tyre stiffness (tyres stand on fixed pads)">
      <Real unit="N/m" start="250000"/>
    </ScalarVariable>
    <!-- index 18 -->
    <ScalarVariable name="c_tyre" valueReference="18" causality="parameter" variability="tunable" initial="exact"
      description="Tyre damping">
      <Real unit="N.s/m" start="100"/>
    </ScalarVariable>
    <!-- index 19 -->
    <ScalarVariable name="y_start" valueReference="19" causality="parameter" variability="fixed" initial="exact"
      description="Static suspension displacement = operating point (linearization point when linear=true)">
      <Real unit="m" start="-0.05"/>
    </ScalarVariable>
    <!-- index 20 -->
    <ScalarVariable name="nSubSteps" valueReference="20" causality="parameter" variability="fixed" initial="exact"
      description="Fixed-step RK4 sub-steps per communication step (at least 1)">
      <Integer start="2" min="1"/>
    </ScalarVariable>
    <!-- index 21 -->
    <ScalarVariable name="linear" valueReference="21" causality="parameter" variability="fixed" initial="exact"
      description="Replace the corner springs by their tangent at y_start">
      <Boolean start="false"/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies=""/>
      <Unknown index="5" dependencies="1 2" dependenciesKind="dependent dependent"/>
      <Unknown index="6" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="3"/>
      <Unknown index="4"/>
      <Unknown index="5"/>
      <Unknown index="6"/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
