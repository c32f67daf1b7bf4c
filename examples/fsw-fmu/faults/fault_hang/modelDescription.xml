<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="fault_hang" guid="{5b1f0c52-0d6e-4d1e-9a51-7a3c2f0e1b04}"
  description="test FMU: the rate-feedback law, then an endless loop in doStep at t >= fault_at_s"
  generationTool="adcs-mc examples/fsw-fmu (hand-written C)" variableNamingConvention="flat"
  numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="fault_hang" canHandleVariableCommunicationStepSize="true"
    canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="false"
    canGetAndSetFMUstate="false" canSerializeFMUstate="false" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
    <Unit name="T"><BaseUnit kg="1" s="-2" A="-1"/></Unit>
    <Unit name="A.m2"><BaseUnit A="1" m="2"/></Unit>
    <Unit name="N.m.s"><BaseUnit kg="1" m="2" s="-1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="errors and warnings (always logged)"/>
    <Category name="logAll" description="everything, with debug logging on"/>
  </LogCategories>
  <DefaultExperiment startTime="0.0" stopTime="200.0" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="gyro_x_rad_s" valueReference="0" causality="input" variability="continuous"
      description="latest gyro sample, body x">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="gyro_y_rad_s" valueReference="1" causality="input" variability="continuous"
      description="latest gyro sample, body y">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="gyro_z_rad_s" valueReference="2" causality="input" variability="continuous"
      description="latest gyro sample, body z">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="mag_x_T" valueReference="3" causality="input" variability="continuous"
      description="latest magnetometer sample, body x">
      <Real unit="T" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="mag_y_T" valueReference="4" causality="input" variability="continuous"
      description="latest magnetometer sample, body y">
      <Real unit="T" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="mag_z_T" valueReference="5" causality="input" variability="continuous"
      description="latest magnetometer sample, body z">
      <Real unit="T" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="m_cmd_x_Am2" valueReference="6" causality="output" variability="discrete" initial="calculated"
      description="commanded magnetic dipole, body x">
      <Real unit="A.m2"/>
    </ScalarVariable>
    <ScalarVariable name="m_cmd_y_Am2" valueReference="7" causality="output" variability="discrete" initial="calculated"
      description="commanded magnetic dipole, body y">
      <Real unit="A.m2"/>
    </ScalarVariable>
    <ScalarVariable name="m_cmd_z_Am2" valueReference="8" causality="output" variability="discrete" initial="calculated"
      description="commanded magnetic dipole, body z">
      <Real unit="A.m2"/>
    </ScalarVariable>
    <ScalarVariable name="gain_Nms" valueReference="9" causality="parameter" variability="fixed" initial="exact"
      description="detumbling gain k">
      <Real unit="N.m.s" start="1.6246e-4"/>
    </ScalarVariable>
    <ScalarVariable name="wait_s" valueReference="10" causality="parameter" variability="fixed" initial="exact"
      description="control is on for t_k >= wait_s">
      <Real unit="s" start="30.0"/>
    </ScalarVariable>
    <ScalarVariable name="fault_at_s" valueReference="11" causality="parameter" variability="fixed" initial="exact"
      description="the fault happens at the first doStep with t >= fault_at_s">
      <Real unit="s" start="100.0"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
