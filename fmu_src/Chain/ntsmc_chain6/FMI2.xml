<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="ntsmc_chain6"
  description="6-link planar chain (point masses at the link ends, viscous joint friction) integrated by fixed-step RK4 with the input torques held over each step; outputs its nominal M0 (row-major), h0 = C0 + G0"
  guid="{01406774-880d-5fbd-9521-09e91cb7aee3}"
  version="@NTSMC_FMU_VERSION@"
  generationTool="ntsmc"
  license="BSD-2-Clause"
  variableNamingConvention="structured"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="ntsmc_chain6"
    needsExecutionTool="false"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="false">
    <SourceFiles>
      <File name="fmi2Functions.c"/>
      <File name="cosimulation.c"/>
      <File name="model.c"/>
      <File name="ntsmc_plants.c"/>
    </SourceFiles>
  </CoSimulation>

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
    <!-- index 1 -->
    <ScalarVariable name="time" valueReference="0" description="Simulation time" causality="independent" variability="continuous">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="g" valueReference="1" description="Gravity, m/s2 (finite and &gt;= 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="9.81" unit="m/s2" min="0.0"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="friction" valueReference="2" description="The joint friction b_i qdot_i acts on the plant (the nominal outputs M0, h0 leave it out)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="h_max" valueReference="3" description="Largest RK4 step: a communication step H takes ceil(H/h_max) steps of equal size (&gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.0001" unit="s"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="m[1]" valueReference="4" description="Point mass at the end of link 1, kg (finite and &gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="1.0" unit="kg"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="m[2]" valueReference="5" description="Point mass at the end of link 2, kg (finite and &gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="1.0" unit="kg"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="m[3]" valueReference="6" description="Point mass at the end of link 3, kg (finite and &gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="1.0" unit="kg"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="m[4]" valueReference="7" description="Point mass at the end of link 4, kg (finite and &gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="1.0" unit="kg"/>
    </ScalarVariable>
    <!-- index 9 -->
    <ScalarVariable name="m[5]" valueReference="8" description="Point mass at the end of link 5, kg (finite and &gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="1.0" unit="kg"/>
    </ScalarVariable>
    <!-- index 10 -->
    <ScalarVariable name="m[6]" valueReference="9" description="Point mass at the end of link 6, kg (finite and &gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="1.0" unit="kg"/>
    </ScalarVariable>
    <!-- index 11 -->
    <ScalarVariable name="l[1]" valueReference="10" description="Length of link 1, m (finite and &gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="1.0" unit="m"/>
    </ScalarVariable>
    <!-- index 12 -->
    <ScalarVariable name="l[2]" valueReference="11" description="Length of link 2, m (finite and &gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="1.0" unit="m"/>
    </ScalarVariable>
    <!-- index 13 -->
    <ScalarVariable name="l[3]" valueReference="12" description="Length of link 3, m (finite and &gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="1.0" unit="m"/>
    </ScalarVariable>
    <!-- index 14 -->
    <ScalarVariable name="l[4]" valueReference="13" description="Length of link 4, m (finite and &gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="1.0" unit="m"/>
    </ScalarVariable>
    <!-- index 15 -->
    <ScalarVariable name="l[5]" valueReference="14" description="Length of link 5, m (finite and &gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="1.0" unit="m"/>
    </ScalarVariable>
    <!-- index 16 -->
    <ScalarVariable name="l[6]" valueReference="15" description="Length of link 6, m (finite and &gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="1.0" unit="m"/>
    </ScalarVariable>
    <!-- index 17 -->
    <ScalarVariable name="b[1]" valueReference="16" description="Viscous friction of joint 1 (unmodelled), N.m.s/rad (finite and &gt;= 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.1" unit="N.m.s/rad" min="0.0"/>
    </ScalarVariable>
    <!-- index 18 -->
    <ScalarVariable name="b[2]" valueReference="17" description="Viscous friction of joint 2 (unmodelled), N.m.s/rad (finite and &gt;= 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.1" unit="N.m.s/rad" min="0.0"/>
    </ScalarVariable>
    <!-- index 19 -->
    <ScalarVariable name="b[3]" valueReference="18" description="Viscous friction of joint 3 (unmodelled), N.m.s/rad (finite and &gt;= 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.1" unit="N.m.s/rad" min="0.0"/>
    </ScalarVariable>
    <!-- index 20 -->
    <ScalarVariable name="b[4]" valueReference="19" description="Viscous friction of joint 4 (unmodelled), N.m.s/rad (finite and &gt;= 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.1" unit="N.m.s/rad" min="0.0"/>
    </ScalarVariable>
    <!-- index 21 -->
    <ScalarVariable name="b[5]" valueReference="20" description="Viscous friction of joint 5 (unmodelled), N.m.s/rad (finite and &gt;= 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.1" unit="N.m.s/rad" min="0.0"/>
    </ScalarVariable>
    <!-- index 22 -->
    <ScalarVariable name="b[6]" valueReference="21" description="Viscous friction of joint 6 (unmodelled), N.m.s/rad (finite and &gt;= 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.1" unit="N.m.s/rad" min="0.0"/>
    </ScalarVariable>
    <!-- index 23 -->
    <ScalarVariable name="tau[1]" valueReference="22" description="Applied torque of joint 1, held over the step" causality="input" variability="continuous">
      <Real start="0.0" unit="N.m"/>
    </ScalarVariable>
    <!-- index 24 -->
    <ScalarVariable name="tau[2]" valueReference="23" description="Applied torque of joint 2, held over the step" causality="input" variability="continuous">
      <Real start="0.0" unit="N.m"/>
    </ScalarVariable>
    <!-- index 25 -->
    <ScalarVariable name="tau[3]" valueReference="24" description="Applied torque of joint 3, held over the step" causality="input" variability="continuous">
      <Real start="0.0" unit="N.m"/>
    </ScalarVariable>
    <!-- index 26 -->
    <ScalarVariable name="tau[4]" valueReference="25" description="Applied torque of joint 4, held over the step" causality="input" variability="continuous">
      <Real start="0.0" unit="N.m"/>
    </ScalarVariable>
    <!-- index 27 -->
    <ScalarVariable name="tau[5]" valueReference="26" description="Applied torque of joint 5, held over the step" causality="input" variability="continuous">
      <Real start="0.0" unit="N.m"/>
    </ScalarVariable>
    <!-- index 28 -->
    <ScalarVariable name="tau[6]" valueReference="27" description="Applied torque of joint 6, held over the step" causality="input" variability="continuous">
      <Real start="0.0" unit="N.m"/>
    </ScalarVariable>
    <!-- index 29 -->
    <ScalarVariable name="q[1]" valueReference="28" description="Angle of joint 1; the start value is q(0)" causality="output" variability="continuous" initial="exact">
      <Real start="1.2" unit="rad"/>
    </ScalarVariable>
    <!-- index 30 -->
    <ScalarVariable name="q[2]" valueReference="29" description="Angle of joint 2; the start value is q(0)" causality="output" variability="continuous" initial="exact">
      <Real start="0.7" unit="rad"/>
    </ScalarVariable>
    <!-- index 31 -->
    <ScalarVariable name="q[3]" valueReference="30" description="Angle of joint 3; the start value is q(0)" causality="output" variability="continuous" initial="exact">
      <Real start="0.7" unit="rad"/>
    </ScalarVariable>
    <!-- index 32 -->
    <ScalarVariable name="q[4]" valueReference="31" description="Angle of joint 4; the start value is q(0)" causality="output" variability="continuous" initial="exact">
      <Real start="0.7" unit="rad"/>
    </ScalarVariable>
    <!-- index 33 -->
    <ScalarVariable name="q[5]" valueReference="32" description="Angle of joint 5; the start value is q(0)" causality="output" variability="continuous" initial="exact">
      <Real start="0.7" unit="rad"/>
    </ScalarVariable>
    <!-- index 34 -->
    <ScalarVariable name="q[6]" valueReference="33" description="Angle of joint 6; the start value is q(0)" causality="output" variability="continuous" initial="exact">
      <Real start="0.7" unit="rad"/>
    </ScalarVariable>
    <!-- index 35 -->
    <ScalarVariable name="qdot[1]" valueReference="34" description="Angular velocity of joint 1; the start value is qdot(0)" causality="output" variability="continuous" initial="exact">
      <Real start="0.0" unit="rad/s"/>
    </ScalarVariable>
    <!-- index 36 -->
    <ScalarVariable name="qdot[2]" valueReference="35" description="Angular velocity of joint 2; the start value is qdot(0)" causality="output" variability="continuous" initial="exact">
      <Real start="0.0" unit="rad/s"/>
    </ScalarVariable>
    <!-- index 37 -->
    <ScalarVariable name="qdot[3]" valueReference="36" description="Angular velocity of joint 3; the start value is qdot(0)" causality="output" variability="continuous" initial="exact">
      <Real start="0.0" unit="rad/s"/>
    </ScalarVariable>
    <!-- index 38 -->
    <ScalarVariable name="qdot[4]" valueReference="37" description="Angular velocity of joint 4; the start value is qdot(0)" causality="output" variability="continuous" initial="exact">
      <Real start="0.0" unit="rad/s"/>
    </ScalarVariable>
    <!-- index 39 -->
    <ScalarVariable name="qdot[5]" valueReference="38" description="Angular velocity of joint 5; the start value is qdot(0)" causality="output" variability="continuous" initial="exact">
      <Real start="0.0" unit="rad/s"/>
    </ScalarVariable>
    <!-- index 40 -->
    <ScalarVariable name="qdot[6]" valueReference="39" description="Angular velocity of joint 6; the start value is qdot(0)" causality="output" variability="continuous" initial="exact">
      <Real start="0.0" unit="rad/s"/>
    </ScalarVariable>
    <!-- index 41 -->
    <ScalarVariable name="h0[1]" valueReference="40" description="Nominal h0 = C0 + G0 of joint 1 at the current state, for a controller's use_external_model" causality="output" variability="continuous">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 42 -->
    <ScalarVariable name="h0[2]" valueReference="41" description="Nominal h0 = C0 + G0 of joint 2 at the current state, for a controller's use_external_model" causality="output" variability="continuous">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 43 -->
    <ScalarVariable name="h0[3]" valueReference="42" description="Nominal h0 = C0 + G0 of joint 3 at the current state, for a controller's use_external_model" causality="output" variability="continuous">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 44 -->
    <ScalarVariable name="h0[4]" valueReference="43" description="Nominal h0 = C0 + G0 of joint 4 at the current state, for a controller's use_external_model" causality="output" variability="continuous">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 45 -->
    <ScalarVariable name="h0[5]" valueReference="44" description="Nominal h0 = C0 + G0 of joint 5 at the current state, for a controller's use_external_model" causality="output" variability="continuous">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 46 -->
    <ScalarVariable name="h0[6]" valueReference="45" description="Nominal h0 = C0 + G0 of joint 6 at the current state, for a controller's use_external_model" causality="output" variability="continuous">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 47 -->
    <ScalarVariable name="M0[1,1]" valueReference="46" description="Nominal inertia matrix M0, row 1, column 1, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 48 -->
    <ScalarVariable name="M0[1,2]" valueReference="47" description="Nominal inertia matrix M0, row 1, column 2, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 49 -->
    <ScalarVariable name="M0[1,3]" valueReference="48" description="Nominal inertia matrix M0, row 1, column 3, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 50 -->
    <ScalarVariable name="M0[1,4]" valueReference="49" description="Nominal inertia matrix M0, row 1, column 4, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 51 -->
    <ScalarVariable name="M0[1,5]" valueReference="50" description="Nominal inertia matrix M0, row 1, column 5, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 52 -->
    <ScalarVariable name="M0[1,6]" valueReference="51" description="Nominal inertia matrix M0, row 1, column 6, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 53 -->
    <ScalarVariable name="M0[2,1]" valueReference="52" description="Nominal inertia matrix M0, row 2, column 1, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 54 -->
    <ScalarVariable name="M0[2,2]" valueReference="53" description="Nominal inertia matrix M0, row 2, column 2, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 55 -->
    <ScalarVariable name="M0[2,3]" valueReference="54" description="Nominal inertia matrix M0, row 2, column 3, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 56 -->
    <ScalarVariable name="M0[2,4]" valueReference="55" description="Nominal inertia matrix M0, row 2, column 4, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 57 -->
    <ScalarVariable name="M0[2,5]" valueReference="56" description="Nominal inertia matrix M0, row 2, column 5, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 58 -->
    <ScalarVariable name="M0[2,6]" valueReference="57" description="Nominal inertia matrix M0, row 2, column 6, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 59 -->
    <ScalarVariable name="M0[3,1]" valueReference="58" description="Nominal inertia matrix M0, row 3, column 1, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 60 -->
    <ScalarVariable name="M0[3,2]" valueReference="59" description="Nominal inertia matrix M0, row 3, column 2, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 61 -->
    <ScalarVariable name="M0[3,3]" valueReference="60" description="Nominal inertia matrix M0, row 3, column 3, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 62 -->
    <ScalarVariable name="M0[3,4]" valueReference="61" description="Nominal inertia matrix M0, row 3, column 4, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 63 -->
    <ScalarVariable name="M0[3,5]" valueReference="62" description="Nominal inertia matrix M0, row 3, column 5, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 64 -->
    <ScalarVariable name="M0[3,6]" valueReference="63" description="Nominal inertia matrix M0, row 3, column 6, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 65 -->
    <ScalarVariable name="M0[4,1]" valueReference="64" description="Nominal inertia matrix M0, row 4, column 1, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 66 -->
    <ScalarVariable name="M0[4,2]" valueReference="65" description="Nominal inertia matrix M0, row 4, column 2, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 67 -->
    <ScalarVariable name="M0[4,3]" valueReference="66" description="Nominal inertia matrix M0, row 4, column 3, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 68 -->
    <ScalarVariable name="M0[4,4]" valueReference="67" description="Nominal inertia matrix M0, row 4, column 4, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 69 -->
    <ScalarVariable name="M0[4,5]" valueReference="68" description="Nominal inertia matrix M0, row 4, column 5, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 70 -->
    <ScalarVariable name="M0[4,6]" valueReference="69" description="Nominal inertia matrix M0, row 4, column 6, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 71 -->
    <ScalarVariable name="M0[5,1]" valueReference="70" description="Nominal inertia matrix M0, row 5, column 1, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 72 -->
    <ScalarVariable name="M0[5,2]" valueReference="71" description="Nominal inertia matrix M0, row 5, column 2, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 73 -->
    <ScalarVariable name="M0[5,3]" valueReference="72" description="Nominal inertia matrix M0, row 5, column 3, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 74 -->
    <ScalarVariable name="M0[5,4]" valueReference="73" description="Nominal inertia matrix M0, row 5, column 4, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 75 -->
    <ScalarVariable name="M0[5,5]" valueReference="74" description="Nominal inertia matrix M0, row 5, column 5, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 76 -->
    <ScalarVariable name="M0[5,6]" valueReference="75" description="Nominal inertia matrix M0, row 5, column 6, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 77 -->
    <ScalarVariable name="M0[6,1]" valueReference="76" description="Nominal inertia matrix M0, row 6, column 1, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 78 -->
    <ScalarVariable name="M0[6,2]" valueReference="77" description="Nominal inertia matrix M0, row 6, column 2, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 79 -->
    <ScalarVariable name="M0[6,3]" valueReference="78" description="Nominal inertia matrix M0, row 6, column 3, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 80 -->
    <ScalarVariable name="M0[6,4]" valueReference="79" description="Nominal inertia matrix M0, row 6, column 4, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 81 -->
    <ScalarVariable name="M0[6,5]" valueReference="80" description="Nominal inertia matrix M0, row 6, column 5, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 82 -->
    <ScalarVariable name="M0[6,6]" valueReference="81" description="Nominal inertia matrix M0, row 6, column 6, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="29" dependencies=""/>
      <Unknown index="30" dependencies=""/>
      <Unknown index="31" dependencies=""/>
      <Unknown index="32" dependencies=""/>
      <Unknown index="33" dependencies=""/>
      <Unknown index="34" dependencies=""/>
      <Unknown index="35" dependencies=""/>
      <Unknown index="36" dependencies=""/>
      <Unknown index="37" dependencies=""/>
      <Unknown index="38" dependencies=""/>
      <Unknown index="39" dependencies=""/>
      <Unknown index="40" dependencies=""/>
      <Unknown index="41" dependencies=""/>
      <Unknown index="42" dependencies=""/>
      <Unknown index="43" dependencies=""/>
      <Unknown index="44" dependencies=""/>
      <Unknown index="45" dependencies=""/>
      <Unknown index="46" dependencies=""/>
      <Unknown index="47" dependencies=""/>
      <Unknown index="48" dependencies=""/>
      <Unknown index="49" dependencies=""/>
      <Unknown index="50" dependencies=""/>
      <Unknown index="51" dependencies=""/>
      <Unknown index="52" dependencies=""/>
      <Unknown index="53" dependencies=""/>
      <Unknown index="54" dependencies=""/>
      <Unknown index="55" dependencies=""/>
      <Unknown index="56" dependencies=""/>
      <Unknown index="57" dependencies=""/>
      <Unknown index="58" dependencies=""/>
      <Unknown index="59" dependencies=""/>
      <Unknown index="60" dependencies=""/>
      <Unknown index="61" dependencies=""/>
      <Unknown index="62" dependencies=""/>
      <Unknown index="63" dependencies=""/>
      <Unknown index="64" dependencies=""/>
      <Unknown index="65" dependencies=""/>
      <Unknown index="66" dependencies=""/>
      <Unknown index="67" dependencies=""/>
      <Unknown index="68" dependencies=""/>
      <Unknown index="69" dependencies=""/>
      <Unknown index="70" dependencies=""/>
      <Unknown index="71" dependencies=""/>
      <Unknown index="72" dependencies=""/>
      <Unknown index="73" dependencies=""/>
      <Unknown index="74" dependencies=""/>
      <Unknown index="75" dependencies=""/>
      <Unknown index="76" dependencies=""/>
      <Unknown index="77" dependencies=""/>
      <Unknown index="78" dependencies=""/>
      <Unknown index="79" dependencies=""/>
      <Unknown index="80" dependencies=""/>
      <Unknown index="81" dependencies=""/>
      <Unknown index="82" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="41"/>
      <Unknown index="42"/>
      <Unknown index="43"/>
      <Unknown index="44"/>
      <Unknown index="45"/>
      <Unknown index="46"/>
      <Unknown index="47"/>
      <Unknown index="48"/>
      <Unknown index="49"/>
      <Unknown index="50"/>
      <Unknown index="51"/>
      <Unknown index="52"/>
      <Unknown index="53"/>
      <Unknown index="54"/>
      <Unknown index="55"/>
      <Unknown index="56"/>
      <Unknown index="57"/>
      <Unknown index="58"/>
      <Unknown index="59"/>
      <Unknown index="60"/>
      <Unknown index="61"/>
      <Unknown index="62"/>
      <Unknown index="63"/>
      <Unknown index="64"/>
      <Unknown index="65"/>
      <Unknown index="66"/>
      <Unknown index="67"/>
      <Unknown index="68"/>
      <Unknown index="69"/>
      <Unknown index="70"/>
      <Unknown index="71"/>
      <Unknown index="72"/>
      <Unknown index="73"/>
      <Unknown index="74"/>
      <Unknown index="75"/>
      <Unknown index="76"/>
      <Unknown index="77"/>
      <Unknown index="78"/>
      <Unknown index="79"/>
      <Unknown index="80"/>
      <Unknown index="81"/>
      <Unknown index="82"/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
