<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="ntsmc_controller"
  description="Nonsingular terminal sliding-mode controllers of Tran and Kang (2015) for a two-joint arm: ST-NTSMC, NTSMC (sign, sat, smooth) and C-TSMC, sampled at the communication step"
  guid="@INSTANTIATION_TOKEN@"
  version="@NTSMC_FMU_VERSION@"
  generationTool="ntsmc"
  license="BSD-2-Clause"
  variableNamingConvention="structured"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="ntsmc_controller"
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
      <File name="ntsmc_core.c"/>
      <File name="ntsmc_actuator.c"/>
    </SourceFiles>
  </CoSimulation>

  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="1/s"><BaseUnit s="-1"/></Unit>
    <Unit name="1/s2"><BaseUnit s="-2"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
    <Unit name="rad/s2"><BaseUnit rad="1" s="-2"/></Unit>
    <Unit name="rad/s3"><BaseUnit rad="1" s="-3"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
  </UnitDefinitions>

  <TypeDefinitions>
    <SimpleType name="Law">
      <Enumeration>
        <Item name="st-ntsmc" value="0" description="ST-NTSMC (28)-(30)"/>
        <Item name="ntsmc-sign" value="1" description="NTSMC sign (20)"/>
        <Item name="ntsmc-sat" value="2" description="NTSMC sat (20)"/>
        <Item name="ntsmc-smooth" value="3" description="NTSMC smooth (20), Remark 8"/>
        <Item name="c-tsmc" value="4" description="C-TSMC (52)"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="AntiWindup">
      <Enumeration>
        <Item name="none" value="0" description="plain saturation: z of (30) integrates on while a torque saturates"/>
        <Item name="conditioned" value="1" description="a step of z of (30) that would deepen the saturation is dropped, so z stays in the box of the torques the actuator can give"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="Discretisation">
      <Enumeration>
        <Item name="explicit" value="0" description="forward Euler of (30), sign(s) in (20)"/>
        <Item name="implicit" value="1" description="the implicit super-twisting step with the residual estimate for law st-ntsmc, the projection sign law for ntsmc-sign; the other laws refuse it"/>
      </Enumeration>
    </SimpleType>
  </TypeDefinitions>

  <LogCategories>
    <Category name="logEvents" description="Mode changes: instantiation, initialization, parameters accepted, termination, reset"/>
    <Category name="logStatusWarning" description="Warnings"/>
    <Category name="logStatusError" description="Refused calls and failed steps, with the reason (on by default)"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="10" stepSize="1e-4"/>

  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="time" valueReference="0" description="Simulation time" causality="independent" variability="continuous">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="law" valueReference="1" description="Control law: 0 ST-NTSMC (28)-(30), 1 NTSMC (20) with sign(s), 2 NTSMC with sat(s/boundary_layer), 3 NTSMC with s/(||s||+boundary_layer) (Remark 8), 4 C-TSMC (52)" causality="parameter" variability="fixed" initial="exact">
      <Enumeration declaredType="Law" start="0"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="use_external_reference" valueReference="2" description="true: the reference comes from the inputs q_d, qdot_d, qddot_d; false: the internal reference q_d,i = offset_i + amplitude_i sin(omega t + phase_i), (50) by default" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="use_external_model" valueReference="3" description="true: the nominal model comes from the inputs M0 and h0 = C0 + G0; false: the built-in two-link arm (48) with m1, m2, l1, l2, g" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="beta1[1]" valueReference="4" description="Surface (3): linear gain beta1, joint 1 (&gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="12.0" unit="1/s"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="beta1[2]" valueReference="5" description="Surface (3): linear gain beta1, joint 2 (&gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="12.0" unit="1/s"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="beta2[1]" valueReference="6" description="Surface (3): terminal gain beta2, joint 1 (&gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="10.0"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="beta2[2]" valueReference="7" description="Surface (3): terminal gain beta2, joint 2 (&gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="10.0"/>
    </ScalarVariable>
    <!-- index 9 -->
    <ScalarVariable name="alpha" valueReference="8" description="Surface (3): exponent alpha, 0 &lt; alpha &lt; 1" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.3"/>
    </ScalarVariable>
    <!-- index 10 -->
    <ScalarVariable name="lambda" valueReference="9" description="Surface (3): decay rate lambda of the terminal term e^(-lambda t), t counted from the start time (&gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="3.0" unit="1/s"/>
    </ScalarVariable>
    <!-- index 11 -->
    <ScalarVariable name="eps_guard" valueReference="10" description="Surface (3): error norm below which (eps^T eps)^-alpha is frozen, the guard at eps = 0 (&gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="1e-09" unit="rad"/>
    </ScalarVariable>
    <!-- index 12 -->
    <ScalarVariable name="k1[1]" valueReference="11" description="ST-NTSMC (30): super-twisting gain k1, joint 1 (&gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="9.0"/>
    </ScalarVariable>
    <!-- index 13 -->
    <ScalarVariable name="k1[2]" valueReference="12" description="ST-NTSMC (30): super-twisting gain k1, joint 2 (&gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="9.0"/>
    </ScalarVariable>
    <!-- index 14 -->
    <ScalarVariable name="k2[1]" valueReference="13" description="ST-NTSMC (30): super-twisting integral gain k2, joint 1 (&gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="5.0" unit="rad/s3"/>
    </ScalarVariable>
    <!-- index 15 -->
    <ScalarVariable name="k2[2]" valueReference="14" description="ST-NTSMC (30): super-twisting integral gain k2, joint 2 (&gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="5.0" unit="rad/s3"/>
    </ScalarVariable>
    <!-- index 16 -->
    <ScalarVariable name="eta[1]" valueReference="15" description="NTSMC (20): switching gain eta, joint 1 (&gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="15.0" unit="rad/s2"/>
    </ScalarVariable>
    <!-- index 17 -->
    <ScalarVariable name="eta[2]" valueReference="16" description="NTSMC (20): switching gain eta, joint 2 (&gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="15.0" unit="rad/s2"/>
    </ScalarVariable>
    <!-- index 18 -->
    <ScalarVariable name="boundary_layer" valueReference="17" description="NTSMC (20), Remark 8: boundary layer of sat and smooth switching (&gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.05" unit="rad/s"/>
    </ScalarVariable>
    <!-- index 19 -->
    <ScalarVariable name="beta[1]" valueReference="18" description="C-TSMC (52): surface gain beta, joint 1 (&gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="10.0"/>
    </ScalarVariable>
    <!-- index 20 -->
    <ScalarVariable name="beta[2]" valueReference="19" description="C-TSMC (52): surface gain beta, joint 2 (&gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="10.0"/>
    </ScalarVariable>
    <!-- index 21 -->
    <ScalarVariable name="eta1[1]" valueReference="20" description="C-TSMC (52): linear reaching gain eta1, joint 1 (&gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="25.0" unit="1/s2"/>
    </ScalarVariable>
    <!-- index 22 -->
    <ScalarVariable name="eta1[2]" valueReference="21" description="C-TSMC (52): linear reaching gain eta1, joint 2 (&gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="25.0" unit="1/s2"/>
    </ScalarVariable>
    <!-- index 23 -->
    <ScalarVariable name="eta2[1]" valueReference="22" description="C-TSMC (52): power reaching gain eta2, joint 1 (&gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="45.0"/>
    </ScalarVariable>
    <!-- index 24 -->
    <ScalarVariable name="eta2[2]" valueReference="23" description="C-TSMC (52): power reaching gain eta2, joint 2 (&gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="45.0"/>
    </ScalarVariable>
    <!-- index 25 -->
    <ScalarVariable name="gamma" valueReference="24" description="C-TSMC (52): surface exponent gamma, 1 &lt; gamma &lt; 2" causality="parameter" variability="tunable" initial="exact">
      <Real start="1.5"/>
    </ScalarVariable>
    <!-- index 26 -->
    <ScalarVariable name="phi" valueReference="25" description="C-TSMC (52): reaching exponent phi, 0 &lt; phi &lt; 1" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.3"/>
    </ScalarVariable>
    <!-- index 27 -->
    <ScalarVariable name="offset[1]" valueReference="26" description="Internal reference: offset of joint 1" causality="parameter" variability="tunable" initial="exact">
      <Real start="1.0" unit="rad"/>
    </ScalarVariable>
    <!-- index 28 -->
    <ScalarVariable name="offset[2]" valueReference="27" description="Internal reference: offset of joint 2" causality="parameter" variability="tunable" initial="exact">
      <Real start="1.0" unit="rad"/>
    </ScalarVariable>
    <!-- index 29 -->
    <ScalarVariable name="amplitude[1]" valueReference="28" description="Internal reference: amplitude of joint 1" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.2" unit="rad"/>
    </ScalarVariable>
    <!-- index 30 -->
    <ScalarVariable name="amplitude[2]" valueReference="29" description="Internal reference: amplitude of joint 2" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.2" unit="rad"/>
    </ScalarVariable>
    <!-- index 31 -->
    <ScalarVariable name="omega" valueReference="30" description="Internal reference: angular frequency (&gt;= 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="1.5707963267948966" unit="rad/s" min="0"/>
    </ScalarVariable>
    <!-- index 32 -->
    <ScalarVariable name="phase[1]" valueReference="31" description="Internal reference: phase of joint 1" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.0" unit="rad"/>
    </ScalarVariable>
    <!-- index 33 -->
    <ScalarVariable name="phase[2]" valueReference="32" description="Internal reference: phase of joint 2" causality="parameter" variability="tunable" initial="exact">
      <Real start="-1.5707963267948966" unit="rad"/>
    </ScalarVariable>
    <!-- index 34 -->
    <ScalarVariable name="m1" valueReference="33" description="Built-in nominal arm: mass of link 1 (&gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="1.0" unit="kg"/>
    </ScalarVariable>
    <!-- index 35 -->
    <ScalarVariable name="m2" valueReference="34" description="Built-in nominal arm: mass of link 2 (&gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="1.0" unit="kg"/>
    </ScalarVariable>
    <!-- index 36 -->
    <ScalarVariable name="l1" valueReference="35" description="Built-in nominal arm: length of link 1 (&gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="1.0" unit="m"/>
    </ScalarVariable>
    <!-- index 37 -->
    <ScalarVariable name="l2" valueReference="36" description="Built-in nominal arm: length of link 2 (&gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="1.0" unit="m"/>
    </ScalarVariable>
    <!-- index 38 -->
    <ScalarVariable name="g" valueReference="37" description="Built-in nominal arm: gravity (&gt;= 0)" causality="parameter" variability="tunable" initial="exact">
      <Real start="9.81" unit="m/s2" min="0"/>
    </ScalarVariable>
    <!-- index 39 -->
    <ScalarVariable name="q[1]" valueReference="38" description="Measured angle of joint 1" causality="input" variability="continuous">
      <Real start="0.0" unit="rad"/>
    </ScalarVariable>
    <!-- index 40 -->
    <ScalarVariable name="q[2]" valueReference="39" description="Measured angle of joint 2" causality="input" variability="continuous">
      <Real start="0.0" unit="rad"/>
    </ScalarVariable>
    <!-- index 41 -->
    <ScalarVariable name="qdot[1]" valueReference="40" description="Measured angular velocity of joint 1" causality="input" variability="continuous">
      <Real start="0.0" unit="rad/s"/>
    </ScalarVariable>
    <!-- index 42 -->
    <ScalarVariable name="qdot[2]" valueReference="41" description="Measured angular velocity of joint 2" causality="input" variability="continuous">
      <Real start="0.0" unit="rad/s"/>
    </ScalarVariable>
    <!-- index 43 -->
    <ScalarVariable name="q_d[1]" valueReference="42" description="Reference angle of joint 1 (used if use_external_reference)" causality="input" variability="continuous">
      <Real start="0.0" unit="rad"/>
    </ScalarVariable>
    <!-- index 44 -->
    <ScalarVariable name="q_d[2]" valueReference="43" description="Reference angle of joint 2 (used if use_external_reference)" causality="input" variability="continuous">
      <Real start="0.0" unit="rad"/>
    </ScalarVariable>
    <!-- index 45 -->
    <ScalarVariable name="qdot_d[1]" valueReference="44" description="Reference velocity of joint 1 (used if use_external_reference)" causality="input" variability="continuous">
      <Real start="0.0" unit="rad/s"/>
    </ScalarVariable>
    <!-- index 46 -->
    <ScalarVariable name="qdot_d[2]" valueReference="45" description="Reference velocity of joint 2 (used if use_external_reference)" causality="input" variability="continuous">
      <Real start="0.0" unit="rad/s"/>
    </ScalarVariable>
    <!-- index 47 -->
    <ScalarVariable name="qddot_d[1]" valueReference="46" description="Reference acceleration of joint 1 (used if use_external_reference)" causality="input" variability="continuous">
      <Real start="0.0" unit="rad/s2"/>
    </ScalarVariable>
    <!-- index 48 -->
    <ScalarVariable name="qddot_d[2]" valueReference="47" description="Reference acceleration of joint 2 (used if use_external_reference)" causality="input" variability="continuous">
      <Real start="0.0" unit="rad/s2"/>
    </ScalarVariable>
    <!-- index 49 -->
    <ScalarVariable name="M0[1,1]" valueReference="48" description="Nominal inertia matrix M0, row 1, column 1 (used if use_external_model)" causality="input" variability="continuous">
      <Real start="1.0" unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 50 -->
    <ScalarVariable name="M0[1,2]" valueReference="49" description="Nominal inertia matrix M0, row 1, column 2 (used if use_external_model)" causality="input" variability="continuous">
      <Real start="0.0" unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 51 -->
    <ScalarVariable name="M0[2,1]" valueReference="50" description="Nominal inertia matrix M0, row 2, column 1 (used if use_external_model)" causality="input" variability="continuous">
      <Real start="0.0" unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 52 -->
    <ScalarVariable name="M0[2,2]" valueReference="51" description="Nominal inertia matrix M0, row 2, column 2 (used if use_external_model)" causality="input" variability="continuous">
      <Real start="1.0" unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 53 -->
    <ScalarVariable name="h0[1]" valueReference="52" description="Nominal C0 + G0, joint 1 (used if use_external_model)" causality="input" variability="continuous">
      <Real start="0.0" unit="N.m"/>
    </ScalarVariable>
    <!-- index 54 -->
    <ScalarVariable name="h0[2]" valueReference="53" description="Nominal C0 + G0, joint 2 (used if use_external_model)" causality="input" variability="continuous">
      <Real start="0.0" unit="N.m"/>
    </ScalarVariable>
    <!-- index 55 -->
    <ScalarVariable name="tau[1]" valueReference="54" description="Control torque of joint 1: u_k from the inputs at the current communication point, to be held until the next" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 56 -->
    <ScalarVariable name="tau[2]" valueReference="55" description="Control torque of joint 2: u_k from the inputs at the current communication point, to be held until the next" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 57 -->
    <ScalarVariable name="s[1]" valueReference="56" description="Sliding variable of joint 1: surface (3) for laws 0-3, e + beta sig(edot)^gamma for law 4" causality="output" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <!-- index 58 -->
    <ScalarVariable name="s[2]" valueReference="57" description="Sliding variable of joint 2: surface (3) for laws 0-3, e + beta sig(edot)^gamma for law 4" causality="output" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <!-- index 59 -->
    <ScalarVariable name="e[1]" valueReference="58" description="Tracking error q - q_d of joint 1" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 60 -->
    <ScalarVariable name="e[2]" valueReference="59" description="Tracking error q - q_d of joint 2" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 61 -->
    <ScalarVariable name="edot[1]" valueReference="60" description="Tracking error velocity qdot - qdot_d of joint 1" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index 62 -->
    <ScalarVariable name="edot[2]" valueReference="61" description="Tracking error velocity qdot - qdot_d of joint 2" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index 63 -->
    <ScalarVariable name="z[1]" valueReference="62" description="Super-twisting integral state z_k of (30) and (32), joint 1 (stays at its start value for laws 1-4); the start value is z(0)" causality="output" variability="discrete" initial="exact">
      <Real start="0.0" unit="rad/s2"/>
    </ScalarVariable>
    <!-- index 64 -->
    <ScalarVariable name="z[2]" valueReference="63" description="Super-twisting integral state z_k of (30) and (32), joint 2 (stays at its start value for laws 1-4); the start value is z(0)" causality="output" variability="discrete" initial="exact">
      <Real start="0.0" unit="rad/s2"/>
    </ScalarVariable>
    <!-- index 65 -->
    <ScalarVariable name="compensate_delay" valueReference="64" description="true: when q and qdot were not set since the last doStep (a master that steps every FMU, then exchanges), predict them at the current time by one RK4 step of the nominal model with the held torque plus the residual of an earlier step held at the nearest torque (docs/equations.md, Stale measurement); false: use the inputs as they are, except with discretisation = implicit, which predicts them in either case" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <!-- index 66 -->
    <ScalarVariable name="tau_max[1]" valueReference="65" description="Actuator limit of (47): the applied torque tau[1] is clamped to [-tau_max[1], tau_max[1]] (&gt; 0; INF: no limit)" causality="parameter" variability="tunable" initial="exact">
      <Real start="INF" unit="N.m"/>
    </ScalarVariable>
    <!-- index 67 -->
    <ScalarVariable name="tau_max[2]" valueReference="66" description="Actuator limit of (47): the applied torque tau[2] is clamped to [-tau_max[2], tau_max[2]] (&gt; 0; INF: no limit)" causality="parameter" variability="tunable" initial="exact">
      <Real start="INF" unit="N.m"/>
    </ScalarVariable>
    <!-- index 68 -->
    <ScalarVariable name="anti_windup" valueReference="67" description="What z of (30) does while a torque saturates: 0 none (plain saturation, z integrates on), 1 conditioned (a step that would deepen the saturation is dropped and z stays in the box of the torques the actuator can give; docs/equations.md, Actuator limits)" causality="parameter" variability="fixed" initial="exact">
      <Enumeration declaredType="AntiWindup" start="1"/>
    </ScalarVariable>
    <!-- index 69 -->
    <ScalarVariable name="discretisation" valueReference="68" description="Sampled form of the switching term of (20), (30): 0 explicit (forward Euler of (30), sign(s) in (20)), 1 implicit (the implicit super-twisting step for law 0, the projection sign law for law 1, each with the residual estimate and the zero-order-hold landing; other laws refuse it)" causality="parameter" variability="fixed" initial="exact">
      <Enumeration declaredType="Discretisation" start="0"/>
    </ScalarVariable>
    <!-- index 70 -->
    <ScalarVariable name="Ts" valueReference="69" description="Sample time the implicit discretisation assumes; doStep's communication step must equal it when discretisation = 1 (&gt; 0)" causality="parameter" variability="fixed" initial="exact">
      <Real start="0.0001" unit="s"/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="55" dependencies="39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 54"/>
      <Unknown index="56" dependencies="39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 54"/>
      <Unknown index="57" dependencies="39 40 41 43 44 45"/>
      <Unknown index="58" dependencies="39 40 42 43 44 46"/>
      <Unknown index="59" dependencies="39 43"/>
      <Unknown index="60" dependencies="40 44"/>
      <Unknown index="61" dependencies="41 45"/>
      <Unknown index="62" dependencies="42 46"/>
      <Unknown index="63" dependencies=""/>
      <Unknown index="64" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="55"/>
      <Unknown index="56"/>
      <Unknown index="57"/>
      <Unknown index="58"/>
      <Unknown index="59"/>
      <Unknown index="60"/>
      <Unknown index="61"/>
      <Unknown index="62"/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
