<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="BadLimiter"
  guid="{3e9d7a51-2c84-4f0b-b6e1-9a7c5d20f4b8}"
  description="Limiter with a first-order lag, der(y) = (clamp(u, u_min, u_max) - y)/tau, whose fmi2Reset does not restore its state: it cannot save its state (canGetAndSetFMUstate=false) and after fmi2Reset and a new initialization y keeps the value the last simulation ended with, as the reset of some exporters does. Linear inside its limits. doStep is exact for u held over the step."
  generationTool="dfid-fmi (hand-written C)"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="BadLimiter"
    canHandleVariableCommunicationStepSize="true"
    canBeInstantiatedOnlyOncePerProcess="false"
    canGetAndSetFMUstate="false"
    canSerializeFMUstate="false"
    canNotUseMemoryManagementFunctions="true"/>

  <LogCategories>
    <Category name="logStatusError" description="Error messages"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>

  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="u" valueReference="1" causality="input" variability="continuous"
      description="Input">
      <Real start="0"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="y" valueReference="2" causality="output" variability="continuous" initial="calculated"
      description="The limited input through the lag">
      <Real/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="tau" valueReference="3" causality="parameter" variability="fixed" initial="exact"
      description="Time constant of the lag" >
      <Real start="0.002" unit="s" min="1e-9"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="u_min" valueReference="4" causality="parameter" variability="fixed" initial="exact"
      description="Lower limit">
      <Real start="-10"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="u_max" valueReference="5" causality="parameter" variability="fixed" initial="exact"
      description="Upper limit">
      <Real start="10"/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2"/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
