<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="3.0"
  modelName="ntsmc_plant"
  description="Two-link planar arm (47)-(49) of Tran and Kang (2015) with switchable friction and disturbance, integrated by fixed-step RK4 with the input torque held over each step"
  instantiationToken="@INSTANTIATION_TOKEN@"
  version="@NTSMC_FMU_VERSION@"
  generationTool="ntsmc"
  license="BSD-2-Clause"
  variableNamingConvention="structured">

  <CoSimulation
    modelIdentifier="ntsmc_plant"
    needsExecutionTool="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canGetAndSetFMUState="true"
    canSerializeFMUState="true"
    providesDirectionalDerivatives="false"
    providesAdjointDerivatives="false"
    canHandleVariableCommunicationStepSize="true"
    maxOutputDerivativeOrder="0"
    providesIntermediateUpdate="false"
    mightReturnEarlyFromDoStep="false"
    canReturnEarlyAfterIntermediateUpdate="false"
    hasEventMode="false"/>

  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logEvents" description="Mode changes: instantiation, initialization, parameters accepted, termination, reset"/>
    <Category name="logStatusWarning" description="Warnings"/>
    <Category name="logStatusError" description="Refused calls and failed steps, with the reason (on by default)"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="10" stepSize="1e-4"/>

  <ModelVariables>
    <Float64 name="time" valueReference="0" description="Simulation time" causality="independent" variability="continuous" unit="s"/>
    <Float64 name="m1" valueReference="1" description="Mass of link 1 (&gt; 0)" causality="parameter" variability="tunable" initial="exact" start="1.0" unit="kg"/>
    <Float64 name="m2" valueReference="2" description="Mass of link 2, payload included (&gt; 0)" causality="parameter" variability="tunable" initial="exact" start="1.0" unit="kg"/>
    <Float64 name="l1" valueReference="3" description="Length of link 1 (&gt; 0)" causality="parameter" variability="tunable" initial="exact" start="1.0" unit="m"/>
    <Float64 name="l2" valueReference="4" description="Length of link 2 (&gt; 0)" causality="parameter" variability="tunable" initial="exact" start="1.0" unit="m"/>
    <Float64 name="g" valueReference="5" description="Gravity (&gt;= 0)" causality="parameter" variability="tunable" initial="exact" start="9.81" unit="m/s2" min="0"/>
    <Boolean name="friction" valueReference="6" description="Friction F = friction_scale (qdot1 + 2 sin q1, 0.5 sin q2) of (49) acts on the arm" causality="parameter" variability="fixed" initial="exact" start="true"/>
    <Boolean name="disturbance" valueReference="7" description="Disturbance tau_d = A (sin(w t), cos(2 w t)) of (49) acts on the arm (A = 0.2, w = 1 as printed)" causality="parameter" variability="fixed" initial="exact" start="true"/>
    <Float64 name="h_max" valueReference="8" description="Largest RK4 step: a communication step H takes ceil(H/h_max) steps of equal size (&gt; 0)" causality="parameter" variability="tunable" initial="exact" start="0.0001" unit="s"/>
    <Float64 name="tau[1]" valueReference="9" description="Applied torque of joint 1, held over the communication step" causality="input" variability="continuous" start="0.0" unit="N.m"/>
    <Float64 name="tau[2]" valueReference="10" description="Applied torque of joint 2, held over the communication step" causality="input" variability="continuous" start="0.0" unit="N.m"/>
    <Float64 name="q[1]" valueReference="11" description="Angle of joint 1; the start value is q(0), (51) by default" causality="output" variability="continuous" initial="exact" start="1.3" unit="rad"/>
    <Float64 name="q[2]" valueReference="12" description="Angle of joint 2; the start value is q(0), (51) by default" causality="output" variability="continuous" initial="exact" start="0.3" unit="rad"/>
    <Float64 name="qdot[1]" valueReference="13" description="Angular velocity of joint 1; the start value is qdot(0), (51) by default" causality="output" variability="continuous" initial="exact" start="0.0" unit="rad/s"/>
    <Float64 name="qdot[2]" valueReference="14" description="Angular velocity of joint 2; the start value is qdot(0), (51) by default" causality="output" variability="continuous" initial="exact" start="0.0" unit="rad/s"/>
    <Float64 name="friction_scale" valueReference="15" description="Factor on the friction F of (49) (&gt;= 0; 1 as printed)" causality="parameter" variability="tunable" initial="exact" start="1.0" min="0"/>
    <Float64 name="disturbance_amplitude" valueReference="16" description="A of the disturbance tau_d = A (sin(w t), cos(2 w t)) (&gt;= 0; 0.2 as printed in (49))" causality="parameter" variability="tunable" initial="exact" start="0.2" unit="N.m" min="0"/>
    <Float64 name="disturbance_frequency" valueReference="17" description="w of the disturbance tau_d = A (sin(w t), cos(2 w t)) (&gt; 0; 1 as printed in (49))" causality="parameter" variability="tunable" initial="exact" start="1.0" unit="rad/s"/>
  </ModelVariables>

  <ModelStructure>
    <Output valueReference="11" dependencies=""/>
    <Output valueReference="12" dependencies=""/>
    <Output valueReference="13" dependencies=""/>
    <Output valueReference="14" dependencies=""/>
  </ModelStructure>

</fmiModelDescription>
