<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="bdot" guid="{5b1f0c52-0d6e-4d1e-9a51-7a3c2f0e1a02}"
  description="normalised B-dot law m = -(k / |b|) d(b_hat)/dt, low-pass filtered derivative (adcs-mc's built-in bdot)"
  generationTool="adcs-mc examples/fsw-fmu (hand-written C)" variableNamingConvention="flat"
  numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="bdot" canHandleVariableCommunicationStepSize="true"
    canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="false"
    canGetAndSetFMUstate="false" canSerializeFMUstate="false" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="T"><BaseUnit kg="1" s="-2" A="-1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="A.m2"><BaseUnit A="1" m="2"/></Unit>
    <Unit name="N.m.s"><BaseUnit kg="1" m="2" s="-1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="errors and warnings (always logged)"/>
    <Category name="logAll" description="everything, with debug logging on"/>
  </LogCategories>
  <DefaultExperiment startTime="0.0" stopTime="200.0" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="mag_x_T" valueReference="0" causality="input" variability="continuous"
      description="latest magnetometer sample, body x">
      <Real unit="T" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="mag_y_T" valueReference="1" causality="input" variability="continuous"
      description="latest magnetometer sample, body y">
      <Real unit="T" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="mag_z_T" valueReference="2" causality="input" variability="continuous"
      description="latest magnetometer sample, body z">
      <Real unit="T" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="mag_age_s" valueReference="3" causality="input" variability="continuous"
      description="t_k minus the time the magnetometer sample was taken">
      <Real unit="s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="m_cmd_x_Am2" valueReference="4" causality="output" variability="discrete" initial="calculated"
      description="commanded magnetic dipole, body x">
      <Real unit="A.m2"/>
    </ScalarVariable>
    <ScalarVariable name="m_cmd_y_Am2" valueReference="5" causality="output" variability="discrete" initial="calculated"
      description="commanded magnetic dipole, body y">
      <Real unit="A.m2"/>
    </ScalarVariable>
    <ScalarVariable name="m_cmd_z_Am2" valueReference="6" causality="output" variability="discrete" initial="calculated"
      description="commanded magnetic dipole, body z">
      <Real unit="A.m2"/>
    </ScalarVariable>
    <ScalarVariable name="gain_Nms" valueReference="7" causality="parameter" variability="fixed" initial="exact"
      description="detumbling gain k">
      <Real unit="N.m.s" start="1.6246e-4"/>
    </ScalarVariable>
    <ScalarVariable name="wait_s" valueReference="8" causality="parameter" variability="fixed" initial="exact"
      description="control is on for t_k >= wait_s">
      <Real unit="s" start="30.0"/>
    </ScalarVariable>
    <ScalarVariable name="filter_tau_s" valueReference="9" causality="parameter" variability="fixed" initial="exact"
      description="time constant of the d(b_hat)/dt low-pass">
      <Real unit="s" start="0.5"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="5"/>
      <Unknown index="6"/>
      <Unknown index="7"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="5"/>
      <Unknown index="6"/>
      <Unknown index="7"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
