<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="BadState"
  guid="{c41d9a7e-05b2-4e3f-b8a6-7d2e1f90c58b}"
  description="Backlash (play operator, dead band of half-width b) whose FMU-state restore is incomplete: it declares canGetAndSetFMUstate=true, but its output y is held in a global variable outside the saved state, so fmi2SetFMUstate does not bring y back. fmi2Reset and initialization do. One instance per process (the global)."
  generationTool="dfid-fmi (hand-written C)"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="BadState"
    canHandleVariableCommunicationStepSize="true"
    canBeInstantiatedOnlyOncePerProcess="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    canNotUseMemoryManagementFunctions="true"/>

  <LogCategories>
    <Category name="logStatusError" description="Error messages"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>

  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="u" valueReference="1" causality="input" variability="continuous"
      description="Input">
      <Real start="0" min="-1" max="1"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="y" valueReference="2" causality="output" variability="continuous" initial="calculated"
      description="Output of the backlash">
      <Real/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="b" valueReference="3" causality="parameter" variability="fixed" initial="exact"
      description="Half-width of the dead band (must be >= 0)">
      <Real start="0.05" min="0"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="y_start" valueReference="4" causality="parameter" variability="fixed" initial="exact"
      description="Initial output">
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
