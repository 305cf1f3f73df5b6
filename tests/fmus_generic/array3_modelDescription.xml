<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Array3" instantiationToken="{7d2e9b1a-0c4f-4a8e-9f3b-5e6d7c8b9a03}"
  description="FMI 3.0 test FMU: standard step semantics, scalar types" generationTool="quadfmu tests" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="Array3" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUState="false"/>
  <TypeDefinitions>
    <EnumerationType name="Mode"><Item name="a" value="1"/><Item name="b" value="2"/><Item name="c" value="3"/></EnumerationType>
  </TypeDefinitions>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="k" valueReference="1" causality="parameter" variability="tunable" start="1"/>
    <Float32 name="u" valueReference="2" causality="input" start="0.5"/>
    <Float64 name="x" valueReference="3" causality="output" initial="exact" start="1"/>
    <Int8 name="n" valueReference="4" causality="output" variability="discrete"/>
    <UInt64 name="big" valueReference="5" causality="output" variability="discrete"/>
    <Int16 name="i16" valueReference="6" causality="input" variability="discrete" start="3"/>
    <Int64 name="m" valueReference="7" causality="output" variability="discrete"/>
    <Boolean name="odd" valueReference="8" causality="output" variability="discrete"/>
    <Float32 name="f32" valueReference="9" causality="output"/>
    <Enumeration name="mode" declaredType="Mode" valueReference="10" causality="output" variability="discrete"/>
    <UInt8 name="u8" valueReference="11" causality="input" variability="discrete" start="7"/>
    <UInt32 name="u32" valueReference="12" causality="output" variability="discrete"/>
    <Float64 name="y" valueReference="13" causality="output"><Dimension start="3"/></Float64>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="3"/>
    <Output valueReference="4"/>
    <Output valueReference="5"/>
    <Output valueReference="7"/>
    <Output valueReference="8"/>
    <Output valueReference="9"/>
    <Output valueReference="10"/>
    <Output valueReference="12"/>
  </ModelStructure>
</fmiModelDescription>
