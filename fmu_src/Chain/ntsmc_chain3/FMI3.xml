<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="3.0"
  modelName="ntsmc_chain3"
  description="3-link planar chain (point masses at the link ends, viscous joint friction) integrated by fixed-step RK4 with the input torques held over each step; outputs its nominal M0 (row-major), h0 = C0 + G0"
  instantiationToken="{723433d3-7ced-59e8-8fc9-9297f3c51aab}"
  version="@NTSMC_FMU_VERSION@"
  generationTool="ntsmc"
  license="BSD-2-Clause"
  variableNamingConvention="structured">

  <CoSimulation
    modelIdentifier="ntsmc_chain3"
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
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N.m.s/rad"><BaseUnit kg="1" m="2" s="-1" rad="-1"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logEvents" description="Mode changes: instantiation, initialization, parameters accepted, termination, reset"/>
    <Category name="logStatusWarning" description="Warnings"/>
    <Category name="logStatusError" description="Refused calls and failed steps, with the reason (on by default)"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="5" stepSize="1e-4"/>

  <ModelVariables>
    <Float64 name="time" valueReference="0" description="Simulation time" causality="independent" variability="continuous" unit="s"/>
    <Float64 name="g" valueReference="1" description="Gravity, m/s2 (finite and &gt;= 0)" causality="parameter" variability="tunable" initial="exact" start="9.81" unit="m/s2" min="0.0"/>
    <Boolean name="friction" valueReference="2" description="The joint friction b_i qdot_i acts on the plant (the nominal outputs M0, h0 leave it out)" causality="parameter" variability="fixed" initial="exact" start="true"/>
    <Float64 name="h_max" valueReference="3" description="Largest RK4 step: a communication step H takes ceil(H/h_max) steps of equal size (&gt; 0)" causality="parameter" variability="tunable" initial="exact" start="0.0001" unit="s"/>
    <Float64 name="m[1]" valueReference="4" description="Point mass at the end of link 1, kg (finite and &gt; 0)" causality="parameter" variability="tunable" initial="exact" start="1.0" unit="kg"/>
    <Float64 name="m[2]" valueReference="5" description="Point mass at the end of link 2, kg (finite and &gt; 0)" causality="parameter" variability="tunable" initial="exact" start="1.0" unit="kg"/>
    <Float64 name="m[3]" valueReference="6" description="Point mass at the end of link 3, kg (finite and &gt; 0)" causality="parameter" variability="tunable" initial="exact" start="1.0" unit="kg"/>
    <Float64 name="l[1]" valueReference="7" description="Length of link 1, m (finite and &gt; 0)" causality="parameter" variability="tunable" initial="exact" start="1.0" unit="m"/>
    <Float64 name="l[2]" valueReference="8" description="Length of link 2, m (finite and &gt; 0)" causality="parameter" variability="tunable" initial="exact" start="1.0" unit="m"/>
    <Float64 name="l[3]" valueReference="9" description="Length of link 3, m (finite and &gt; 0)" causality="parameter" variability="tunable" initial="exact" start="1.0" unit="m"/>
    <Float64 name="b[1]" valueReference="10" description="Viscous friction of joint 1 (unmodelled), N.m.s/rad (finite and &gt;= 0)" causality="parameter" variability="tunable" initial="exact" start="0.1" unit="N.m.s/rad" min="0.0"/>
    <Float64 name="b[2]" valueReference="11" description="Viscous friction of joint 2 (unmodelled), N.m.s/rad (finite and &gt;= 0)" causality="parameter" variability="tunable" initial="exact" start="0.1" unit="N.m.s/rad" min="0.0"/>
    <Float64 name="b[3]" valueReference="12" description="Viscous friction of joint 3 (unmodelled), N.m.s/rad (finite and &gt;= 0)" causality="parameter" variability="tunable" initial="exact" start="0.1" unit="N.m.s/rad" min="0.0"/>
    <Float64 name="tau[1]" valueReference="13" description="Applied torque of joint 1, held over the step" causality="input" variability="continuous" start="0.0" unit="N.m"/>
    <Float64 name="tau[2]" valueReference="14" description="Applied torque of joint 2, held over the step" causality="input" variability="continuous" start="0.0" unit="N.m"/>
    <Float64 name="tau[3]" valueReference="15" description="Applied torque of joint 3, held over the step" causality="input" variability="continuous" start="0.0" unit="N.m"/>
    <Float64 name="q[1]" valueReference="16" description="Angle of joint 1; the start value is q(0)" causality="output" variability="continuous" initial="exact" start="1.2" unit="rad"/>
    <Float64 name="q[2]" valueReference="17" description="Angle of joint 2; the start value is q(0)" causality="output" variability="continuous" initial="exact" start="0.7" unit="rad"/>
    <Float64 name="q[3]" valueReference="18" description="Angle of joint 3; the start value is q(0)" causality="output" variability="continuous" initial="exact" start="0.7" unit="rad"/>
    <Float64 name="qdot[1]" valueReference="19" description="Angular velocity of joint 1; the start value is qdot(0)" causality="output" variability="continuous" initial="exact" start="0.0" unit="rad/s"/>
    <Float64 name="qdot[2]" valueReference="20" description="Angular velocity of joint 2; the start value is qdot(0)" causality="output" variability="continuous" initial="exact" start="0.0" unit="rad/s"/>
    <Float64 name="qdot[3]" valueReference="21" description="Angular velocity of joint 3; the start value is qdot(0)" causality="output" variability="continuous" initial="exact" start="0.0" unit="rad/s"/>
    <Float64 name="h0[1]" valueReference="22" description="Nominal h0 = C0 + G0 of joint 1 at the current state, for a controller's use_external_model" causality="output" variability="continuous" unit="N.m"/>
    <Float64 name="h0[2]" valueReference="23" description="Nominal h0 = C0 + G0 of joint 2 at the current state, for a controller's use_external_model" causality="output" variability="continuous" unit="N.m"/>
    <Float64 name="h0[3]" valueReference="24" description="Nominal h0 = C0 + G0 of joint 3 at the current state, for a controller's use_external_model" causality="output" variability="continuous" unit="N.m"/>
    <Float64 name="M0[1,1]" valueReference="25" description="Nominal inertia matrix M0, row 1, column 1, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[1,2]" valueReference="26" description="Nominal inertia matrix M0, row 1, column 2, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[1,3]" valueReference="27" description="Nominal inertia matrix M0, row 1, column 3, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[2,1]" valueReference="28" description="Nominal inertia matrix M0, row 2, column 1, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[2,2]" valueReference="29" description="Nominal inertia matrix M0, row 2, column 2, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[2,3]" valueReference="30" description="Nominal inertia matrix M0, row 2, column 3, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[3,1]" valueReference="31" description="Nominal inertia matrix M0, row 3, column 1, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[3,2]" valueReference="32" description="Nominal inertia matrix M0, row 3, column 2, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[3,3]" valueReference="33" description="Nominal inertia matrix M0, row 3, column 3, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
  </ModelVariables>

  <ModelStructure>
    <Output valueReference="16" dependencies=""/>
    <Output valueReference="17" dependencies=""/>
    <Output valueReference="18" dependencies=""/>
    <Output valueReference="19" dependencies=""/>
    <Output valueReference="20" dependencies=""/>
    <Output valueReference="21" dependencies=""/>
    <Output valueReference="22" dependencies=""/>
    <Output valueReference="23" dependencies=""/>
    <Output valueReference="24" dependencies=""/>
    <Output valueReference="25" dependencies=""/>
    <Output valueReference="26" dependencies=""/>
    <Output valueReference="27" dependencies=""/>
    <Output valueReference="28" dependencies=""/>
    <Output valueReference="29" dependencies=""/>
    <Output valueReference="30" dependencies=""/>
    <Output valueReference="31" dependencies=""/>
    <Output valueReference="32" dependencies=""/>
    <Output valueReference="33" dependencies=""/>
    <InitialUnknown valueReference="22"/>
    <InitialUnknown valueReference="23"/>
    <InitialUnknown valueReference="24"/>
    <InitialUnknown valueReference="25"/>
    <InitialUnknown valueReference="26"/>
    <InitialUnknown valueReference="27"/>
    <InitialUnknown valueReference="28"/>
    <InitialUnknown valueReference="29"/>
    <InitialUnknown valueReference="30"/>
    <InitialUnknown valueReference="31"/>
    <InitialUnknown valueReference="32"/>
    <InitialUnknown valueReference="33"/>
  </ModelStructure>

</fmiModelDescription>
