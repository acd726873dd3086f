<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="BadReset"
  guid="{6b0f3c2e-8d41-4a57-9f0e-2c5b7e91d3a4}"
  description="Integrator der(y) = k*u whose fmi2Reset does not restore its state: it cannot save its state (canGetAndSetFMUstate=false) and after fmi2Reset and a new initialization y keeps the value the last simulation ended with, as the reset of some exporters does. Only a new instance starts from y_start again. doStep is exact for u held over the step."
  generationTool="dfid-fmi (hand-written C)"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="BadReset"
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
      description="The integral of k*u">
      <Real/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="k" valueReference="3" causality="parameter" variability="fixed" initial="exact"
      description="gain der(y)/u">
      <Real start="1" min="-1e6"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="y_start" valueReference="4" causality="parameter" variability="fixed" initial="exact"
      description="Initial value of y">
      <Real start="0"/>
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
