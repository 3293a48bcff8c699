<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="third_party_pd" guid="{5b0c1f44-7e1a-4c39-9d2e-3f6a0c8b7d21}"
  description="A plain PD walking controller for the biped plant (eq 15, no gravity compensation), written in C outside the project" author="tests/c/third_party_pd"
  version="1.0" generationTool="hand-written" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="third_party_pd" canHandleVariableCommunicationStepSize="true" canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="false" canSerializeFMUstate="false" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="rad/s"><BaseUnit s="-1" rad="1"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N.m/rad"><BaseUnit kg="1" m="2" s="-2" rad="-1"/></Unit>
    <Unit name="N.m.s/rad"><BaseUnit kg="1" m="2" s="-1" rad="-1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0.0" stopTime="10.0" stepSize="0.001"/>
  <ModelVariables>
    <!-- 1 -->
    <ScalarVariable name="q[1]" valueReference="0" description="Joint coordinate q[1] of the plant (its output q[1])" causality="input" variability="continuous">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <!-- 2 -->
    <ScalarVariable name="q[2]" valueReference="1" description="Joint coordinate q[2] of the plant (its output q[2])" causality="input" variability="continuous">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <!-- 3 -->
    <ScalarVariable name="q[3]" valueReference="2" description="Joint coordinate q[3] of the plant (its output q[3])" causality="input" variability="continuous">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <!-- 4 -->
    <ScalarVariable name="q[4]" valueReference="3" description="Joint coordinate q[4] of the plant (its output q[4])" causality="input" variability="continuous">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <!-- 5 -->
    <ScalarVariable name="q[5]" valueReference="4" description="Joint coordinate q[5] of the plant (its output q[5])" causality="input" variability="continuous">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <!-- 6 -->
    <ScalarVariable name="q[6]" valueReference="5" description="Joint coordinate q[6] of the plant (its output q[6])" causality="input" variability="continuous">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <!-- 7 -->
    <ScalarVariable name="qd[1]" valueReference="6" description="Rate qd[1] of the plant (its output qd[1])" causality="input" variability="continuous">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <!-- 8 -->
    <ScalarVariable name="qd[2]" valueReference="7" description="Rate qd[2] of the plant (its output qd[2])" causality="input" variability="continuous">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <!-- 9 -->
    <ScalarVariable name="qd[3]" valueReference="8" description="Rate qd[3] of the plant (its output qd[3])" causality="input" variability="continuous">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <!-- 10 -->
    <ScalarVariable name="qd[4]" valueReference="9" description="Rate qd[4] of the plant (its output qd[4])" causality="input" variability="continuous">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <!-- 11 -->
    <ScalarVariable name="qd[5]" valueReference="10" description="Rate qd[5] of the plant (its output qd[5])" causality="input" variability="continuous">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <!-- 12 -->
    <ScalarVariable name="qd[6]" valueReference="11" description="Rate qd[6] of the plant (its output qd[6])" causality="input" variability="continuous">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <!-- 13 -->
    <ScalarVariable name="tau[1]" valueReference="12" description="Joint torque tau[1] (zero)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 14 -->
    <ScalarVariable name="tau[2]" valueReference="13" description="Joint torque tau[2] (zero)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 15 -->
    <ScalarVariable name="tau[3]" valueReference="14" description="Joint torque tau[3] (torso PD, eq 15)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 16 -->
    <ScalarVariable name="tau[4]" valueReference="15" description="Joint torque tau[4] (zero)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 17 -->
    <ScalarVariable name="tau[5]" valueReference="16" description="Joint torque tau[5] (zero)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 18 -->
    <ScalarVariable name="tau[6]" valueReference="17" description="Joint torque tau[6] (swing-foot PD, eq 15)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 19 -->
    <ScalarVariable name="kp_torso" valueReference="18" description="Proportional gain of the torso loop (Kp4)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m/rad" start="150.0"/>
    </ScalarVariable>
    <!-- 20 -->
    <ScalarVariable name="kd_torso" valueReference="19" description="Derivative gain of the torso loop (Kd4)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m.s/rad" start="100.0"/>
    </ScalarVariable>
    <!-- 21 -->
    <ScalarVariable name="kp_foot" valueReference="20" description="Proportional gain of the swing-foot loop (Kp6)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m/rad" start="80.0"/>
    </ScalarVariable>
    <!-- 22 -->
    <ScalarVariable name="kd_foot" valueReference="21" description="Derivative gain of the swing-foot loop (Kd6)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m.s/rad" start="10.0"/>
    </ScalarVariable>
    <!-- 23 -->
    <ScalarVariable name="theta_torso" valueReference="22" description="Set point of the absolute torso angle q1+q2+q3" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" start="1.75"/>
    </ScalarVariable>
    <!-- 24 -->
    <ScalarVariable name="theta_foot" valueReference="23" description="Set point of the absolute swing-foot angle q1+q2+q4+q5+q6" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="13" dependencies=""/>
      <Unknown index="14" dependencies=""/>
      <Unknown index="15" dependencies="1 2 3 7 8 9" dependenciesKind="dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="16" dependencies=""/>
      <Unknown index="17" dependencies=""/>
      <Unknown index="18" dependencies="1 2 4 5 6 7 8 10 11 12" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="13"/>
      <Unknown index="14"/>
      <Unknown index="15"/>
      <Unknown index="16"/>
      <Unknown index="17"/>
      <Unknown index="18"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
