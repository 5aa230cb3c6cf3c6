<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="3.0"
  modelName="ntsmc_controller"
  description="Nonsingular terminal sliding-mode controllers of Tran and Kang (2015) for a two-joint arm: ST-NTSMC, NTSMC (sign, sat, smooth) and C-TSMC, sampled at the communication step"
  instantiationToken="@INSTANTIATION_TOKEN@"
  version="@NTSMC_FMU_VERSION@"
  generationTool="ntsmc"
  license="BSD-2-Clause"
  variableNamingConvention="structured">

  <CoSimulation
    modelIdentifier="ntsmc_controller"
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
    <EnumerationType name="Law">
      <Item name="st-ntsmc" value="0" description="ST-NTSMC (28)-(30)"/>
      <Item name="ntsmc-sign" value="1" description="NTSMC sign (20)"/>
      <Item name="ntsmc-sat" value="2" description="NTSMC sat (20)"/>
      <Item name="ntsmc-smooth" value="3" description="NTSMC smooth (20), Remark 8"/>
      <Item name="c-tsmc" value="4" description="C-TSMC (52)"/>
    </EnumerationType>
    <EnumerationType name="AntiWindup">
      <Item name="none" value="0" description="plain saturation: z of (30) integrates on while a torque saturates"/>
      <Item name="conditioned" value="1" description="a step of z of (30) that would deepen the saturation is dropped, so z stays in the box of the torques the actuator can give"/>
    </EnumerationType>
    <EnumerationType name="Discretisation">
      <Item name="explicit" value="0" description="forward Euler of (30), sign(s) in (20)"/>
      <Item name="implicit" value="1" description="the implicit super-twisting step with the residual estimate for law st-ntsmc, the projection sign law for ntsmc-sign; the other laws refuse it"/>
    </EnumerationType>
  </TypeDefinitions>

  <LogCategories>
    <Category name="logEvents" description="Mode changes: instantiation, initialization, parameters accepted, termination, reset"/>
    <Category name="logStatusWarning" description="Warnings"/>
    <Category name="logStatusError" description="Refused calls and failed steps, with the reason (on by default)"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="10" stepSize="1e-4"/>

  <ModelVariables>
    <Float64 name="time" valueReference="0" description="Simulation time" causality="independent" variability="continuous" unit="s"/>
    <Enumeration name="law" valueReference="1" description="Control law: 0 ST-NTSMC (28)-(30), 1 NTSMC (20) with sign(s), 2 NTSMC with sat(s/boundary_layer), 3 NTSMC with s/(||s||+boundary_layer) (Remark 8), 4 C-TSMC (52)" causality="parameter" variability="fixed" initial="exact" declaredType="Law" start="0"/>
    <Boolean name="use_external_reference" valueReference="2" description="true: the reference comes from the inputs q_d, qdot_d, qddot_d; false: the internal reference q_d,i = offset_i + amplitude_i sin(omega t + phase_i), (50) by default" causality="parameter" variability="fixed" initial="exact" start="false"/>
    <Boolean name="use_external_model" valueReference="3" description="true: the nominal model comes from the inputs M0 and h0 = C0 + G0; false: the built-in two-link arm (48) with m1, m2, l1, l2, g" causality="parameter" variability="fixed" initial="exact" start="false"/>
    <Float64 name="beta1[1]" valueReference="4" description="Surface (3): linear gain beta1, joint 1 (&gt; 0)" causality="parameter" variability="tunable" initial="exact" start="12.0" unit="1/s"/>
    <Float64 name="beta1[2]" valueReference="5" description="Surface (3): linear gain beta1, joint 2 (&gt; 0)" causality="parameter" variability="tunable" initial="exact" start="12.0" unit="1/s"/>
    <Float64 name="beta2[1]" valueReference="6" description="Surface (3): terminal gain beta2, joint 1 (&gt; 0)" causality="parameter" variability="tunable" initial="exact" start="10.0"/>
    <Float64 name="beta2[2]" valueReference="7" description="Surface (3): terminal gain beta2, joint 2 (&gt; 0)" causality="parameter" variability="tunable" initial="exact" start="10.0"/>
    <Float64 name="alpha" valueReference="8" description="Surface (3): exponent alpha, 0 &lt; alpha &lt; 1" causality="parameter" variability="tunable" initial="exact" start="0.3"/>
    <Float64 name="lambda" valueReference="9" description="Surface (3): decay rate lambda of the terminal term e^(-lambda t), t counted from the start time (&gt; 0)" causality="parameter" variability="tunable" initial="exact" start="3.0" unit="1/s"/>
    <Float64 name="eps_guard" valueReference="10" description="Surface (3): error norm below which (eps^T eps)^-alpha is frozen, the guard at eps = 0 (&gt; 0)" causality="parameter" variability="tunable" initial="exact" start="1e-09" unit="rad"/>
    <Float64 name="k1[1]" valueReference="11" description="ST-NTSMC (30): super-twisting gain k1, joint 1 (&gt; 0)" causality="parameter" variability="tunable" initial="exact" start="9.0"/>
    <Float64 name="k1[2]" valueReference="12" description="ST-NTSMC (30): super-twisting gain k1, joint 2 (&gt; 0)" causality="parameter" variability="tunable" initial="exact" start="9.0"/>
    <Float64 name="k2[1]" valueReference="13" description="ST-NTSMC (30): super-twisting integral gain k2, joint 1 (&gt; 0)" causality="parameter" variability="tunable" initial="exact" start="5.0" unit="rad/s3"/>
    <Float64 name="k2[2]" valueReference="14" description="ST-NTSMC (30): super-twisting integral gain k2, joint 2 (&gt; 0)" causality="parameter" variability="tunable" initial="exact" start="5.0" unit="rad/s3"/>
    <Float64 name="eta[1]" valueReference="15" description="NTSMC (20): switching gain eta, joint 1 (&gt; 0)" causality="parameter" variability="tunable" initial="exact" start="15.0" unit="rad/s2"/>
    <Float64 name="eta[2]" valueReference="16" description="NTSMC (20): switching gain eta, joint 2 (&gt; 0)" causality="parameter" variability="tunable" initial="exact" start="15.0" unit="rad/s2"/>
    <Float64 name="boundary_layer" valueReference="17" description="NTSMC (20), Remark 8: boundary layer of sat and smooth switching (&gt; 0)" causality="parameter" variability="tunable" initial="exact" start="0.05" unit="rad/s"/>
    <Float64 name="beta[1]" valueReference="18" description="C-TSMC (52): surface gain beta, joint 1 (&gt; 0)" causality="parameter" variability="tunable" initial="exact" start="10.0"/>
    <Float64 name="beta[2]" valueReference="19" description="C-TSMC (52): surface gain beta, joint 2 (&gt; 0)" causality="parameter" variability="tunable" initial="exact" start="10.0"/>
    <Float64 name="eta1[1]" valueReference="20" description="C-TSMC (52): linear reaching gain eta1, joint 1 (&gt; 0)" causality="parameter" variability="tunable" initial="exact" start="25.0" unit="1/s2"/>
    <Float64 name="eta1[2]" valueReference="21" description="C-TSMC (52): linear reaching gain eta1, joint 2 (&gt; 0)" causality="parameter" variability="tunable" initial="exact" start="25.0" unit="1/s2"/>
    <Float64 name="eta2[1]" valueReference="22" description="C-TSMC (52): power reaching gain eta2, joint 1 (&gt; 0)" causality="parameter" variability="tunable" initial="exact" start="45.0"/>
    <Float64 name="eta2[2]" valueReference="23" description="C-TSMC (52): power reaching gain eta2, joint 2 (&gt; 0)" causality="parameter" variability="tunable" initial="exact" start="45.0"/>
    <Float64 name="gamma" valueReference="24" description="C-TSMC (52): surface exponent gamma, 1 &lt; gamma &lt; 2" causality="parameter" variability="tunable" initial="exact" start="1.5"/>
    <Float64 name="phi" valueReference="25" description="C-TSMC (52): reaching exponent phi, 0 &lt; phi &lt; 1" causality="parameter" variability="tunable" initial="exact" start="0.3"/>
    <Float64 name="offset[1]" valueReference="26" description="Internal reference: offset of joint 1" causality="parameter" variability="tunable" initial="exact" start="1.0" unit="rad"/>
    <Float64 name="offset[2]" valueReference="27" description="Internal reference: offset of joint 2" causality="parameter" variability="tunable" initial="exact" start="1.0" unit="rad"/>
    <Float64 name="amplitude[1]" valueReference="28" description="Internal reference: amplitude of joint 1" causality="parameter" variability="tunable" initial="exact" start="0.2" unit="rad"/>
    <Float64 name="amplitude[2]" valueReference="29" description="Internal reference: amplitude of joint 2" causality="parameter" variability="tunable" initial="exact" start="0.2" unit="rad"/>
    <Float64 name="omega" valueReference="30" description="Internal reference: angular frequency (&gt;= 0)" causality="parameter" variability="tunable" initial="exact" start="1.5707963267948966" unit="rad/s" min="0"/>
    <Float64 name="phase[1]" valueReference="31" description="Internal reference: phase of joint 1" causality="parameter" variability="tunable" initial="exact" start="0.0" unit="rad"/>
    <Float64 name="phase[2]" valueReference="32" description="Internal reference: phase of joint 2" causality="parameter" variability="tunable" initial="exact" start="-1.5707963267948966" unit="rad"/>
    <Float64 name="m1" valueReference="33" description="Built-in nominal arm: mass of link 1 (&gt; 0)" causality="parameter" variability="tunable" initial="exact" start="1.0" unit="kg"/>
    <Float64 name="m2" valueReference="34" description="Built-in nominal arm: mass of link 2 (&gt; 0)" causality="parameter" variability="tunable" initial="exact" start="1.0" unit="kg"/>
    <Float64 name="l1" valueReference="35" description="Built-in nominal arm: length of link 1 (&gt; 0)" causality="parameter" variability="tunable" initial="exact" start="1.0" unit="m"/>
    <Float64 name="l2" valueReference="36" description="Built-in nominal arm: length of link 2 (&gt; 0)" causality="parameter" variability="tunable" initial="exact" start="1.0" unit="m"/>
    <Float64 name="g" valueReference="37" description="Built-in nominal arm: gravity (&gt;= 0)" causality="parameter" variability="tunable" initial="exact" start="9.81" unit="m/s2" min="0"/>
    <Float64 name="q[1]" valueReference="38" description="Measured angle of joint 1" causality="input" variability="continuous" start="0.0" unit="rad"/>
    <Float64 name="q[2]" valueReference="39" description="Measured angle of joint 2" causality="input" variability="continuous" start="0.0" unit="rad"/>
    <Float64 name="qdot[1]" valueReference="40" description="Measured angular velocity of joint 1" causality="input" variability="continuous" start="0.0" unit="rad/s"/>
    <Float64 name="qdot[2]" valueReference="41" description="Measured angular velocity of joint 2" causality="input" variability="continuous" start="0.0" unit="rad/s"/>
    <Float64 name="q_d[1]" valueReference="42" description="Reference angle of joint 1 (used if use_external_reference)" causality="input" variability="continuous" start="0.0" unit="rad"/>
    <Float64 name="q_d[2]" valueReference="43" description="Reference angle of joint 2 (used if use_external_reference)" causality="input" variability="continuous" start="0.0" unit="rad"/>
    <Float64 name="qdot_d[1]" valueReference="44" description="Reference velocity of joint 1 (used if use_external_reference)" causality="input" variability="continuous" start="0.0" unit="rad/s"/>
    <Float64 name="qdot_d[2]" valueReference="45" description="Reference velocity of joint 2 (used if use_external_reference)" causality="input" variability="continuous" start="0.0" unit="rad/s"/>
    <Float64 name="qddot_d[1]" valueReference="46" description="Reference acceleration of joint 1 (used if use_external_reference)" causality="input" variability="continuous" start="0.0" unit="rad/s2"/>
    <Float64 name="qddot_d[2]" valueReference="47" description="Reference acceleration of joint 2 (used if use_external_reference)" causality="input" variability="continuous" start="0.0" unit="rad/s2"/>
    <Float64 name="M0[1,1]" valueReference="48" description="Nominal inertia matrix M0, row 1, column 1 (used if use_external_model)" causality="input" variability="continuous" start="1.0" unit="kg.m2"/>
    <Float64 name="M0[1,2]" valueReference="49" description="Nominal inertia matrix M0, row 1, column 2 (used if use_external_model)" causality="input" variability="continuous" start="0.0" unit="kg.m2"/>
    <Float64 name="M0[2,1]" valueReference="50" description="Nominal inertia matrix M0, row 2, column 1 (used if use_external_model)" causality="input" variability="continuous" start="0.0" unit="kg.m2"/>
    <Float64 name="M0[2,2]" valueReference="51" description="Nominal inertia matrix M0, row 2, column 2 (used if use_external_model)" causality="input" variability="continuous" start="1.0" unit="kg.m2"/>
    <Float64 name="h0[1]" valueReference="52" description="Nominal C0 + G0, joint 1 (used if use_external_model)" causality="input" variability="continuous" start="0.0" unit="N.m"/>
    <Float64 name="h0[2]" valueReference="53" description="Nominal C0 + G0, joint 2 (used if use_external_model)" causality="input" variability="continuous" start="0.0" unit="N.m"/>
    <Float64 name="tau[1]" valueReference="54" description="Control torque of joint 1: u_k from the inputs at the current communication point, to be held until the next" causality="output" variability="continuous" initial="calculated" unit="N.m"/>
    <Float64 name="tau[2]" valueReference="55" description="Control torque of joint 2: u_k from the inputs at the current communication point, to be held until the next" causality="output" variability="continuous" initial="calculated" unit="N.m"/>
    <Float64 name="s[1]" valueReference="56" description="Sliding variable of joint 1: surface (3) for laws 0-3, e + beta sig(edot)^gamma for law 4" causality="output" variability="continuous" initial="calculated"/>
    <Float64 name="s[2]" valueReference="57" description="Sliding variable of joint 2: surface (3) for laws 0-3, e + beta sig(edot)^gamma for law 4" causality="output" variability="continuous" initial="calculated"/>
    <Float64 name="e[1]" valueReference="58" description="Tracking error q - q_d of joint 1" causality="output" variability="continuous" initial="calculated" unit="rad"/>
    <Float64 name="e[2]" valueReference="59" description="Tracking error q - q_d of joint 2" causality="output" variability="continuous" initial="calculated" unit="rad"/>
    <Float64 name="edot[1]" valueReference="60" description="Tracking error velocity qdot - qdot_d of joint 1" causality="output" variability="continuous" initial="calculated" unit="rad/s"/>
    <Float64 name="edot[2]" valueReference="61" description="Tracking error velocity qdot - qdot_d of joint 2" causality="output" variability="continuous" initial="calculated" unit="rad/s"/>
    <Float64 name="z[1]" valueReference="62" description="Super-twisting integral state z_k of (30) and (32), joint 1 (stays at its start value for laws 1-4); the start value is z(0)" causality="output" variability="discrete" initial="exact" start="0.0" unit="rad/s2"/>
    <Float64 name="z[2]" valueReference="63" description="Super-twisting integral state z_k of (30) and (32), joint 2 (stays at its start value for laws 1-4); the start value is z(0)" causality="output" variability="discrete" initial="exact" start="0.0" unit="rad/s2"/>
    <Boolean name="compensate_delay" valueReference="64" description="true: when q and qdot were not set since the last doStep (a master that steps every FMU, then exchanges), predict them at the current time by one RK4 step of the nominal model with the held torque plus the residual of an earlier step held at the nearest torque (docs/equations.md, Stale measurement); false: use the inputs as they are, except with discretisation = implicit, which predicts them in either case" causality="parameter" variability="fixed" initial="exact" start="false"/>
    <Float64 name="tau_max[1]" valueReference="65" description="Actuator limit of (47): the applied torque tau[1] is clamped to [-tau_max[1], tau_max[1]] (&gt; 0; INF: no limit)" causality="parameter" variability="tunable" initial="exact" start="INF" unit="N.m"/>
    <Float64 name="tau_max[2]" valueReference="66" description="Actuator limit of (47): the applied torque tau[2] is clamped to [-tau_max[2], tau_max[2]] (&gt; 0; INF: no limit)" causality="parameter" variability="tunable" initial="exact" start="INF" unit="N.m"/>
    <Enumeration name="anti_windup" valueReference="67" description="What z of (30) does while a torque saturates: 0 none (plain saturation, z integrates on), 1 conditioned (a step that would deepen the saturation is dropped and z stays in the box of the torques the actuator can give; docs/equations.md, Actuator limits)" causality="parameter" variability="fixed" initial="exact" declaredType="AntiWindup" start="1"/>
    <Enumeration name="discretisation" valueReference="68" description="Sampled form of the switching term of (20), (30): 0 explicit (forward Euler of (30), sign(s) in (20)), 1 implicit (the implicit super-twisting step for law 0, the projection sign law for law 1, each with the residual estimate and the zero-order-hold landing; other laws refuse it)" causality="parameter" variability="fixed" initial="exact" declaredType="Discretisation" start="0"/>
    <Float64 name="Ts" valueReference="69" description="Sample time the implicit discretisation assumes; doStep's communication step must equal it when discretisation = 1 (&gt; 0)" causality="parameter" variability="fixed" initial="exact" start="0.0001" unit="s"/>
  </ModelVariables>

  <ModelStructure>
    <Output valueReference="54" dependencies="38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53"/>
    <Output valueReference="55" dependencies="38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53"/>
    <Output valueReference="56" dependencies="38 39 40 42 43 44"/>
    <Output valueReference="57" dependencies="38 39 41 42 43 45"/>
    <Output valueReference="58" dependencies="38 42"/>
    <Output valueReference="59" dependencies="39 43"/>
    <Output valueReference="60" dependencies="40 44"/>
    <Output valueReference="61" dependencies="41 45"/>
    <Output valueReference="62" dependencies=""/>
    <Output valueReference="63" dependencies=""/>
    <InitialUnknown valueReference="54"/>
    <InitialUnknown valueReference="55"/>
    <InitialUnknown valueReference="56"/>
    <InitialUnknown valueReference="57"/>
    <InitialUnknown valueReference="58"/>
    <InitialUnknown valueReference="59"/>
    <InitialUnknown valueReference="60"/>
    <InitialUnknown valueReference="61"/>
  </ModelStructure>

</fmiModelDescription>
