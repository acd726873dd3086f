<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="Unrepeatable"
  guid="{2f8e6d14-93ab-4c70-a1d5-e0b7c3f6a289}"
  description="Gain y = k*u + drift*n, n the number of initializations of an instance in this process, counted in the process environment (DFID_DRIFTING_INITS): neither a reset nor a new instance (nor reloading the library) gives the same response twice."
  generationTool="dfid-fmi (hand-written C)"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="Unrepeatable"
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
      description="k*u plus the drift">
      <Real/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="k" valueReference="3" causality="parameter" variability="fixed" initial="exact"
      description="Gain">
      <Real start="1"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="drift" valueReference="4" causality="parameter" variability="fixed" initial="exact"
      description="Output offset per initialization">
      <Real start="0.001"/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies="1"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2"/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
