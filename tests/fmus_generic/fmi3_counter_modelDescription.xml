<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Counter3" instantiationToken="{b6f0a7a2-3c1e-4f59-9d1e-0a5e3f7c1a01}"
  description="Generic orchestrator test FMU (FMI 3.0, Float64)" generationTool="quadfmu tests" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="Counter3" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUState="false"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" description="time"/>
    <Float64 name="u" valueReference="1" causality="input" start="0" description="input"/>
    <Float64 name="k" valueReference="2" causality="parameter" variability="tunable" start="2" description="gain"/>
    <Float64 name="y" valueReference="3" causality="output" description="k*u sampled at t"/>
    <Float64 name="t_step" valueReference="4" causality="output" description="t of the last doStep"/>
    <Float64 name="n" valueReference="5" causality="output" description="steps"/>
    <Float64 name="stop_after" valueReference="6" causality="parameter" variability="fixed" start="0" description="terminateSimulation at this step count (0: never)"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="3"/>
    <Output valueReference="4"/>
    <Output valueReference="5"/>
  </ModelStructure>
  <Annotations>
    <Annotation type="org.fmi-orchestrator.step-semantics"><StepSemantics outputs="start-of-step"/></Annotation>
  </Annotations>
</fmiModelDescription>
