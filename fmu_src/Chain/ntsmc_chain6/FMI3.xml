<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="3.0"
  modelName="ntsmc_chain6"
  description="6-link planar chain (point masses at the link ends, viscous joint friction) integrated by fixed-step RK4 with the input torques held over each step; outputs its nominal M0 (row-major), h0 = C0 + G0"
  instantiationToken="{01406774-880d-5fbd-9521-09e91cb7aee3}"
  version="@NTSMC_FMU_VERSION@"
  generationTool="ntsmc"
  license="BSD-2-Clause"
  variableNamingConvention="structured">

  <CoSimulation
    modelIdentifier="ntsmc_chain6"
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
    <Float64 name="m[4]" valueReference="7" description="Point mass at the end of link 4, kg (finite and &gt; 0)" causality="parameter" variability="tunable" initial="exact" start="1.0" unit="kg"/>
    <Float64 name="m[5]" valueReference="8" description="Point mass at the end of link 5, kg (finite and &gt; 0)" causality="parameter" variability="tunable" initial="exact" start="1.0" unit="kg"/>
    <Float64 name="m[6]" valueReference="9" description="Point mass at the end of link 6, kg (finite and &gt; 0)" causality="parameter" variability="tunable" initial="exact" start="1.0" unit="kg"/>
    <Float64 name="l[1]" valueReference="10" description="Length of link 1, m (finite and &gt; 0)" causality="parameter" variability="tunable" initial="exact" start="1.0" unit="m"/>
    <Float64 name="l[2]" valueReference="11" description="Length of link 2, m (finite and &gt; 0)" causality="parameter" variability="tunable" initial="exact" start="1.0" unit="m"/>
    <Float64 name="l[3]" valueReference="12" description="Length of link 3, m (finite and &gt; 0)" causality="parameter" variability="tunable" initial="exact" start="1.0" unit="m"/>
    <Float64 name="l[4]" valueReference="13" description="Length of link 4, m (finite and &gt; 0)" causality="parameter" variability="tunable" initial="exact" start="1.0" unit="m"/>
    <Float64 name="l[5]" valueReference="14" description="Length of link 5, m (finite and &gt; 0)" causality="parameter" variability="tunable" initial="exact" start="1.0" unit="m"/>
    <Float64 name="l[6]" valueReference="15" description="Length of link 6, m (finite and &gt; 0)" causality="parameter" variability="tunable" initial="exact" start="1.0" unit="m"/>
    <Float64 name="b[1]" valueReference="16" description="Viscous friction of joint 1 (unmodelled), N.m.s/rad (finite and &gt;= 0)" causality="parameter" variability="tunable" initial="exact" start="0.1" unit="N.m.s/rad" min="0.0"/>
    <Float64 name="b[2]" valueReference="17" description="Viscous friction of joint 2 (unmodelled), N.m.s/rad (finite and &gt;= 0)" causality="parameter" variability="tunable" initial="exact" start="0.1" unit="N.m.s/rad" min="0.0"/>
    <Float64 name="b[3]" valueReference="18" description="Viscous friction of joint 3 (unmodelled), N.m.s/rad (finite and &gt;= 0)" causality="parameter" variability="tunable" initial="exact" start="0.1" unit="N.m.s/rad" min="0.0"/>
    <Float64 name="b[4]" valueReference="19" description="Viscous friction of joint 4 (unmodelled), N.m.s/rad (finite and &gt;= 0)" causality="parameter" variability="tunable" initial="exact" start="0.1" unit="N.m.s/rad" min="0.0"/>
    <Float64 name="b[5]" valueReference="20" description="Viscous friction of joint 5 (unmodelled), N.m.s/rad (finite and &gt;= 0)" causality="parameter" variability="tunable" initial="exact" start="0.1" unit="N.m.s/rad" min="0.0"/>
    <Float64 name="b[6]" valueReference="21" description="Viscous friction of joint 6 (unmodelled), N.m.s/rad (finite and &gt;= 0)" causality="parameter" variability="tunable" initial="exact" start="0.1" unit="N.m.s/rad" min="0.0"/>
    <Float64 name="tau[1]" valueReference="22" description="Applied torque of joint 1, held over the step" causality="input" variability="continuous" start="0.0" unit="N.m"/>
    <Float64 name="tau[2]" valueReference="23" description="Applied torque of joint 2, held over the step" causality="input" variability="continuous" start="0.0" unit="N.m"/>
    <Float64 name="tau[3]" valueReference="24" description="Applied torque of joint 3, held over the step" causality="input" variability="continuous" start="0.0" unit="N.m"/>
    <Float64 name="tau[4]" valueReference="25" description="Applied torque of joint 4, held over the step" causality="input" variability="continuous" start="0.0" unit="N.m"/>
    <Float64 name="tau[5]" valueReference="26" description="Applied torque of joint 5, held over the step" causality="input" variability="continuous" start="0.0" unit="N.m"/>
    <Float64 name="tau[6]" valueReference="27" description="Applied torque of joint 6, held over the step" causality="input" variability="continuous" start="0.0" unit="N.m"/>
    <Float64 name="q[1]" valueReference="28" description="Angle of joint 1; the start value is q(0)" causality="output" variability="continuous" initial="exact" start="1.2" unit="rad"/>
    <Float64 name="q[2]" valueReference="29" description="Angle of joint 2; the start value is q(0)" causality="output" variability="continuous" initial="exact" start="0.7" unit="rad"/>
    <Float64 name="q[3]" valueReference="30" description="Angle of joint 3; the start value is q(0)" causality="output" variability="continuous" initial="exact" start="0.7" unit="rad"/>
    <Float64 name="q[4]" valueReference="31" description="Angle of joint 4; the start value is q(0)" causality="output" variability="continuous" initial="exact" start="0.7" unit="rad"/>
    <Float64 name="q[5]" valueReference="32" description="Angle of joint 5; the start value is q(0)" causality="output" variability="continuous" initial="exact" start="0.7" unit="rad"/>
    <Float64 name="q[6]" valueReference="33" description="Angle of joint 6; the start value is q(0)" causality="output" variability="continuous" initial="exact" start="0.7" unit="rad"/>
    <Float64 name="qdot[1]" valueReference="34" description="Angular velocity of joint 1; the start value is qdot(0)" causality="output" variability="continuous" initial="exact" start="0.0" unit="rad/s"/>
    <Float64 name="qdot[2]" valueReference="35" description="Angular velocity of joint 2; the start value is qdot(0)" causality="output" variability="continuous" initial="exact" start="0.0" unit="rad/s"/>
    <Float64 name="qdot[3]" valueReference="36" description="Angular velocity of joint 3; the start value is qdot(0)" causality="output" variability="continuous" initial="exact" start="0.0" unit="rad/s"/>
    <Float64 name="qdot[4]" valueReference="37" description="Angular velocity of joint 4; the start value is qdot(0)" causality="output" variability="continuous" initial="exact" start="0.0" unit="rad/s"/>
    <Float64 name="qdot[5]" valueReference="38" description="Angular velocity of joint 5; the start value is qdot(0)" causality="output" variability="continuous" initial="exact" start="0.0" unit="rad/s"/>
    <Float64 name="qdot[6]" valueReference="39" description="Angular velocity of joint 6; the start value is qdot(0)" causality="output" variability="continuous" initial="exact" start="0.0" unit="rad/s"/>
    <Float64 name="h0[1]" valueReference="40" description="Nominal h0 = C0 + G0 of joint 1 at the current state, for a controller's use_external_model" causality="output" variability="continuous" unit="N.m"/>
    <Float64 name="h0[2]" valueReference="41" description="Nominal h0 = C0 + G0 of joint 2 at the current state, for a controller's use_external_model" causality="output" variability="continuous" unit="N.m"/>
    <Float64 name="h0[3]" valueReference="42" description="Nominal h0 = C0 + G0 of joint 3 at the current state, for a controller's use_external_model" causality="output" variability="continuous" unit="N.m"/>
    <Float64 name="h0[4]" valueReference="43" description="Nominal h0 = C0 + G0 of joint 4 at the current state, for a controller's use_external_model" causality="output" variability="continuous" unit="N.m"/>
    <Float64 name="h0[5]" valueReference="44" description="Nominal h0 = C0 + G0 of joint 5 at the current state, for a controller's use_external_model" causality="output" variability="continuous" unit="N.m"/>
    <Float64 name="h0[6]" valueReference="45" description="Nominal h0 = C0 + G0 of joint 6 at the current state, for a controller's use_external_model" causality="output" variability="continuous" unit="N.m"/>
    <Float64 name="M0[1,1]" valueReference="46" description="Nominal inertia matrix M0, row 1, column 1, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[1,2]" valueReference="47" description="Nominal inertia matrix M0, row 1, column 2, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[1,3]" valueReference="48" description="Nominal inertia matrix M0, row 1, column 3, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[1,4]" valueReference="49" description="Nominal inertia matrix M0, row 1, column 4, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[1,5]" valueReference="50" description="Nominal inertia matrix M0, row 1, column 5, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[1,6]" valueReference="51" description="Nominal inertia matrix M0, row 1, column 6, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[2,1]" valueReference="52" description="Nominal inertia matrix M0, row 2, column 1, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[2,2]" valueReference="53" description="Nominal inertia matrix M0, row 2, column 2, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[2,3]" valueReference="54" description="Nominal inertia matrix M0, row 2, column 3, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[2,4]" valueReference="55" description="Nominal inertia matrix M0, row 2, column 4, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[2,5]" valueReference="56" description="Nominal inertia matrix M0, row 2, column 5, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[2,6]" valueReference="57" description="Nominal inertia matrix M0, row 2, column 6, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[3,1]" valueReference="58" description="Nominal inertia matrix M0, row 3, column 1, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[3,2]" valueReference="59" description="Nominal inertia matrix M0, row 3, column 2, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[3,3]" valueReference="60" description="Nominal inertia matrix M0, row 3, column 3, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[3,4]" valueReference="61" description="Nominal inertia matrix M0, row 3, column 4, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[3,5]" valueReference="62" description="Nominal inertia matrix M0, row 3, column 5, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[3,6]" valueReference="63" description="Nominal inertia matrix M0, row 3, column 6, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[4,1]" valueReference="64" description="Nominal inertia matrix M0, row 4, column 1, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[4,2]" valueReference="65" description="Nominal inertia matrix M0, row 4, column 2, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[4,3]" valueReference="66" description="Nominal inertia matrix M0, row 4, column 3, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[4,4]" valueReference="67" description="Nominal inertia matrix M0, row 4, column 4, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[4,5]" valueReference="68" description="Nominal inertia matrix M0, row 4, column 5, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[4,6]" valueReference="69" description="Nominal inertia matrix M0, row 4, column 6, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[5,1]" valueReference="70" description="Nominal inertia matrix M0, row 5, column 1, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[5,2]" valueReference="71" description="Nominal inertia matrix M0, row 5, column 2, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[5,3]" valueReference="72" description="Nominal inertia matrix M0, row 5, column 3, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[5,4]" valueReference="73" description="Nominal inertia matrix M0, row 5, column 4, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[5,5]" valueReference="74" description="Nominal inertia matrix M0, row 5, column 5, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[5,6]" valueReference="75" description="Nominal inertia matrix M0, row 5, column 6, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[6,1]" valueReference="76" description="Nominal inertia matrix M0, row 6, column 1, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[6,2]" valueReference="77" description="Nominal inertia matrix M0, row 6, column 2, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[6,3]" valueReference="78" description="Nominal inertia matrix M0, row 6, column 3, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[6,4]" valueReference="79" description="Nominal inertia matrix M0, row 6, column 4, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[6,5]" valueReference="80" description="Nominal inertia matrix M0, row 6, column 5, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
    <Float64 name="M0[6,6]" valueReference="81" description="Nominal inertia matrix M0, row 6, column 6, at the current state" causality="output" variability="continuous" unit="kg.m2"/>
  </ModelVariables>

  <ModelStructure>
    <Output valueReference="28" dependencies=""/>
    <Output valueReference="29" dependencies=""/>
    <Output valueReference="30" dependencies=""/>
    <Output valueReference="31" dependencies=""/>
    <Output valueReference="32" dependencies=""/>
    <Output valueReference="33" dependencies=""/>
    <Output valueReference="34" dependencies=""/>
    <Output valueReference="35" dependencies=""/>
    <Output valueReference="36" dependencies=""/>
    <Output valueReference="37" dependencies=""/>
    <Output valueReference="38" dependencies=""/>
    <Output valueReference="39" dependencies=""/>
    <Output valueReference="40" dependencies=""/>
    <Output valueReference="41" dependencies=""/>
    <Output valueReference="42" dependencies=""/>
    <Output valueReference="43" dependencies=""/>
    <Output valueReference="44" dependencies=""/>
    <Output valueReference="45" dependencies=""/>
    <Output valueReference="46" dependencies=""/>
    <Output valueReference="47" dependencies=""/>
    <Output valueReference="48" dependencies=""/>
    <Output valueReference="49" dependencies=""/>
    <Output valueReference="50" dependencies=""/>
    <Output valueReference="51" dependencies=""/>
    <Output valueReference="52" dependencies=""/>
    <Output valueReference="53" dependencies=""/>
    <Output valueReference="54" dependencies=""/>
    <Output valueReference="55" dependencies=""/>
    <Output valueReference="56" dependencies=""/>
    <Output valueReference="57" dependencies=""/>
    <Output valueReference="58" dependencies=""/>
    <Output valueReference="59" dependencies=""/>
    <Output valueReference="60" dependencies=""/>
    <Output valueReference="61" dependencies=""/>
    <Output valueReference="62" dependencies=""/>
    <Output valueReference="63" dependencies=""/>
    <Output valueReference="64" dependencies=""/>
    <Output valueReference="65" dependencies=""/>
    <Output valueReference="66" dependencies=""/>
    <Output valueReference="67" dependencies=""/>
    <Output valueReference="68" dependencies=""/>
    <Output valueReference="69" dependencies=""/>
    <Output valueReference="70" dependencies=""/>
    <Output valueReference="71" dependencies=""/>
    <Output valueReference="72" dependencies=""/>
    <Output valueReference="73" dependencies=""/>
    <Output valueReference="74" dependencies=""/>
    <Output valueReference="75" dependencies=""/>
    <Output valueReference="76" dependencies=""/>
    <Output valueReference="77" dependencies=""/>
    <Output valueReference="78" dependencies=""/>
    <Output valueReference="79" dependencies=""/>
    <Output valueReference="80" dependencies=""/>
    <Output valueReference="81" dependencies=""/>
    <InitialUnknown valueReference="40"/>
    <InitialUnknown valueReference="41"/>
    <InitialUnknown valueReference="42"/>
    <InitialUnknown valueReference="43"/>
    <InitialUnknown valueReference="44"/>
    <InitialUnknown valueReference="45"/>
    <InitialUnknown valueReference="46"/>
    <InitialUnknown valueReference="47"/>
    <InitialUnknown valueReference="48"/>
    <InitialUnknown valueReference="49"/>
    <InitialUnknown valueReference="50"/>
    <InitialUnknown valueReference="51"/>
    <InitialUnknown valueReference="52"/>
    <InitialUnknown valueReference="53"/>
    <InitialUnknown valueReference="54"/>
    <InitialUnknown valueReference="55"/>
    <InitialUnknown valueReference="56"/>
    <InitialUnknown valueReference="57"/>
    <InitialUnknown valueReference="58"/>
    <InitialUnknown valueReference="59"/>
    <InitialUnknown valueReference="60"/>
    <InitialUnknown valueReference="61"/>
    <InitialUnknown valueReference="62"/>
    <InitialUnknown valueReference="63"/>
    <InitialUnknown valueReference="64"/>
    <InitialUnknown valueReference="65"/>
    <InitialUnknown valueReference="66"/>
    <InitialUnknown valueReference="67"/>
    <InitialUnknown valueReference="68"/>
    <InitialUnknown valueReference="69"/>
    <InitialUnknown valueReference="70"/>
    <InitialUnknown valueReference="71"/>
    <InitialUnknown valueReference="72"/>
    <InitialUnknown valueReference="73"/>
    <InitialUnknown valueReference="74"/>
    <InitialUnknown valueReference="75"/>
    <InitialUnknown valueReference="76"/>
    <InitialUnknown valueReference="77"/>
    <InitialUnknown valueReference="78"/>
    <InitialUnknown valueReference="79"/>
    <InitialUnknown valueReference="80"/>
    <InitialUnknown valueReference="81"/>
  </ModelStructure>

</fmiModelDescription>
