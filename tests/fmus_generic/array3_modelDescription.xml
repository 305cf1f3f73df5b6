<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Array3" instantiationToken="{5b8e2c4d-1f3a-4e6b-9c7d-0a1b2c3d4e53}"
  description="FMI 3.0 test FMU: array variables, standard step semantics" generationTool="quadfmu tests" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="Array3" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUState="false"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <UInt64 name="n" valueReference="1" causality="structuralParameter" variability="fixed" start="2"/>
    <Float64 name="A" valueReference="2" causality="parameter" variability="tunable" start="1 2 3 4">
      <Dimension valueReference="1"/><Dimension valueReference="1"/>
    </Float64>
    <Float64 name="u" valueReference="3" causality="input" start="0.5 -1"><Dimension valueReference="1"/></Float64>
    <Float64 name="x" valueReference="4" causality="output" initial="exact" start="1 0"><Dimension valueReference="1"/></Float64>
    <Int32 name="k" valueReference="5" causality="output" variability="discrete"><Dimension start="3"/></Int32>
    <Boolean name="flags" valueReference="6" causality="output" variability="discrete"><Dimension start="2"/></Boolean>
    <Int32 name="stop_after" valueReference="7" causality="parameter" variability="fixed" start="0"/>
    <Float64 name="s" valueReference="8" causality="output"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="4"/>
    <Output valueReference="5"/>
    <Output valueReference="6"/>
    <Output valueReference="8"/>
  </ModelStructure>
</fmiModelDescription>
