<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Typed2" guid="{4c1f3a0e-5d3b-4f59-8a1e-2b7c9d0e1f21}"
  description="FMI 2.0 test FMU: standard step semantics, every FMI 2.0 type" generationTool="quadfmu tests"
  variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="Typed2" canHandleVariableCommunicationStepSize="true"/>
  <TypeDefinitions>
    <SimpleType name="Phase">
      <Enumeration>
        <Item name="one" value="1"/>
        <Item name="two" value="2"/>
        <Item name="three" value="3"/>
      </Enumeration>
    </SimpleType>
  </TypeDefinitions>
  <ModelVariables>
    <ScalarVariable name="k" valueReference="0" causality="parameter" variability="tunable"><Real start="1.0"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="1" causality="input" variability="continuous"><Real start="0.5"/></ScalarVariable>
    <ScalarVariable name="x" valueReference="2" causality="output" variability="continuous" initial="exact"><Real start="1.0"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="3" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="n" valueReference="0" causality="output" variability="discrete" initial="exact"><Integer start="0"/></ScalarVariable>
    <ScalarVariable name="m" valueReference="1" causality="input" variability="discrete"><Integer start="3"/></ScalarVariable>
    <ScalarVariable name="mi" valueReference="2" causality="output" variability="discrete" initial="calculated"><Integer/></ScalarVariable>
    <ScalarVariable name="phase" valueReference="3" causality="output" variability="discrete" initial="calculated"><Enumeration declaredType="Phase"/></ScalarVariable>
    <ScalarVariable name="odd" valueReference="0" causality="output" variability="discrete" initial="calculated"><Boolean/></ScalarVariable>
    <ScalarVariable name="b" valueReference="1" causality="input" variability="discrete"><Boolean start="false"/></ScalarVariable>
    <ScalarVariable name="nb" valueReference="2" causality="output" variability="discrete" initial="calculated"><Boolean/></ScalarVariable>
    <ScalarVariable name="label" valueReference="0" causality="parameter" variability="fixed"><String start="abc"/></ScalarVariable>
    <ScalarVariable name="tag" valueReference="1" causality="output" variability="discrete" initial="calculated"><String/></ScalarVariable>
    <ScalarVariable name="note" valueReference="2" causality="input" variability="discrete"><String start=""/></ScalarVariable>
    <ScalarVariable name="stop_after" valueReference="4" causality="parameter" variability="fixed"><Integer start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies="2"/>
      <Unknown index="5" dependencies=""/>
      <Unknown index="7" dependencies="6"/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="9" dependencies=""/>
      <Unknown index="11" dependencies="10"/>
      <Unknown index="13" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="4"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="11"/>
      <Unknown index="13"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
