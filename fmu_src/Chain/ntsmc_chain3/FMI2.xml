<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="ntsmc_chain3"
  description="3-link planar chain (point masses at the link ends, viscous joint friction) integrated by fixed-step RK4 with the input torques held over each step; outputs its nominal M0 (row-major), h0 = C0 + G0"
  guid="{723433d3-7ced-59e8-8fc9-9297f3c51aab}"
  version="@NTSMC_FMU_VERSION@"
  generationTool="ntsmc"
  license="BSD-2-Clause"
  variableNamingConvention="structured"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="ntsmc_chain3"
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
    <ScalarVariable name="l[1]" valueReference="7" description="Length of link 1, m (finite and &gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="1.0" unit="m"/>
    </ScalarVariable>
    <!-- index 9 -->
    <ScalarVariable name="l[2]" valueReference="8" description="Length of link 2, m (finite and &gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="1.0" unit="m"/>
    </ScalarVariable>
    <!-- index 10 -->
    <ScalarVariable name="l[3]" valueReference="9" description="Length of link 3, m (finite and &gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="1.0" unit="m"/>
    </ScalarVariable>
    <!-- index 11 -->
    <ScalarVariable name="b[1]" valueReference="10" description="Viscous friction of joint 1 (unmodelled), N.m.s/rad (finite and &gt;= 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.1" unit="N.m.s/rad" min="0.0"/>
    </ScalarVariable>
    <!-- index 12 -->
    <ScalarVariable name="b[2]" valueReference="11" description="Viscous friction of joint 2 (unmodelled), N.m.s/rad (finite and &gt;= 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.1" unit="N.m.s/rad" min="0.0"/>
    </ScalarVariable>
    <!-- index 13 -->
    <ScalarVariable name="b[3]" valueReference="12" description="Viscous friction of joint 3 (unmodelled), N.m.s/rad (finite and &gt;= 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.1" unit="N.m.s/rad" min="0.0"/>
    </ScalarVariable>
    <!-- index 14 -->
    <ScalarVariable name="tau[1]" valueReference="13" description="Applied torque of joint 1, held over the step" causality="input" variability="continuous">
      <Real start="0.0" unit="N.m"/>
    </ScalarVariable>
    <!-- index 15 -->
    <ScalarVariable name="tau[2]" valueReference="14" description="Applied torque of joint 2, held over the step" causality="input" variability="continuous">
      <Real start="0.0" unit="N.m"/>
    </ScalarVariable>
    <!-- index 16 -->
    <ScalarVariable name="tau[3]" valueReference="15" description="Applied torque of joint 3, held over the step" causality="input" variability="continuous">
      <Real start="0.0" unit="N.m"/>
    </ScalarVariable>
    <!-- index 17 -->
    <ScalarVariable name="q[1]" valueReference="16" description="Angle of joint 1; the start value is q(0)" causality="output" variability="continuous" initial="exact">
      <Real start="1.2" unit="rad"/>
    </ScalarVariable>
    <!-- index 18 -->
    <ScalarVariable name="q[2]" valueReference="17" description="Angle of joint 2; the start value is q(0)" causality="output" variability="continuous" initial="exact">
      <Real start="0.7" unit="rad"/>
    </ScalarVariable>
    <!-- index 19 -->
    <ScalarVariable name="q[3]" valueReference="18" description="Angle of joint 3; the start value is q(0)" causality="output" variability="continuous" initial="exact">
      <Real start="0.7" unit="rad"/>
    </ScalarVariable>
    <!-- index 20 -->
    <ScalarVariable name="qdot[1]" valueReference="19" description="Angular velocity of joint 1; the start value is qdot(0)" causality="output" variability="continuous" initial="exact">
      <Real start="0.0" unit="rad/s"/>
    </ScalarVariable>
    <!-- index 21 -->
    <ScalarVariable name="qdot[2]" valueReference="20" description="Angular velocity of joint 2; the start value is qdot(0)" causality="output" variability="continuous" initial="exact">
      <Real start="0.0" unit="rad/s"/>
    </ScalarVariable>
    <!-- index 22 -->
    <ScalarVariable name="qdot[3]" valueReference="21" description="Angular velocity of joint 3; the start value is qdot(0)" causality="output" variability="continuous" initial="exact">
      <Real start="0.0" unit="rad/s"/>
    </ScalarVariable>
    <!-- index 23 -->
    <ScalarVariable name="h0[1]" valueReference="22" description="Nominal h0 = C0 + G0 of joint 1 at the current state, for a controller's use_external_model" causality="output" variability="continuous">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 24 -->
    <ScalarVariable name="h0[2]" valueReference="23" description="Nominal h0 = C0 + G0 of joint 2 at the current state, for a controller's use_external_model" causality="output" variability="continuous">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 25 -->
    <ScalarVariable name="h0[3]" valueReference="24" description="Nominal h0 = C0 + G0 of joint 3 at the current state, for a controller's use_external_model" causality="output" variability="continuous">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 26 -->
    <ScalarVariable name="M0[1,1]" valueReference="25" description="Nominal inertia matrix M0, row 1, column 1, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 27 -->
    <ScalarVariable name="M0[1,2]" valueReference="26" description="Nominal inertia matrix M0, row 1, column 2, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 28 -->
    <ScalarVariable name="M0[1,3]" valueReference="27" description="Nominal inertia matrix M0, row 1, column 3, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 29 -->
    <ScalarVariable name="M0[2,1]" valueReference="28" description="Nominal inertia matrix M0, row 2, column 1, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 30 -->
    <ScalarVariable name="M0[2,2]" valueReference="29" description="Nominal inertia matrix M0, row 2, column 2, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 31 -->
    <ScalarVariable name="M0[2,3]" valueReference="30" description="Nominal inertia matrix M0, row 2, column 3, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 32 -->
    <ScalarVariable name="M0[3,1]" valueReference="31" description="Nominal inertia matrix M0, row 3, column 1, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 33 -->
    <ScalarVariable name="M0[3,2]" valueReference="32" description="Nominal inertia matrix M0, row 3, column 2, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 34 -->
    <ScalarVariable name="M0[3,3]" valueReference="33" description="Nominal inertia matrix M0, row 3, column 3, at the current state" causality="output" variability="continuous">
      <Real unit="kg.m2"/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="17" dependencies=""/>
      <Unknown index="18" dependencies=""/>
      <Unknown index="19" dependencies=""/>
      <Unknown index="20" dependencies=""/>
      <Unknown index="21" dependencies=""/>
      <Unknown index="22" dependencies=""/>
      <Unknown index="23" dependencies=""/>
      <Unknown index="24" dependencies=""/>
      <Unknown index="25" dependencies=""/>
      <Unknown index="26" dependencies=""/>
      <Unknown index="27" dependencies=""/>
      <Unknown index="28" dependencies=""/>
      <Unknown index="29" dependencies=""/>
      <Unknown index="30" dependencies=""/>
      <Unknown index="31" dependencies=""/>
      <Unknown index="32" dependencies=""/>
      <Unknown index="33" dependencies=""/>
      <Unknown index="34" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="23"/>
      <Unknown index="24"/>
      <Unknown index="25"/>
      <Unknown index="26"/>
      <Unknown index="27"/>
      <Unknown index="28"/>
      <Unknown index="29"/>
      <Unknown index="30"/>
      <Unknown index="31"/>
      <Unknown index="32"/>
      <Unknown index="33"/>
      <Unknown index="34"/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
