<routes>
    <!-- human drivers (driven by the OVM when a [[types]] entry says so) and the vType drawn CAVs get -->
    <vType id="human" length="5" minGap="2.5" maxSpeed="40" accel="3" decel="7" emergencyDecel="9" sigma="0.5" speedDev="0"
           emissionClass="HBEFA4/PC_petrol_Euro-6ab" color="150,150,150"/>
    <vType id="cav" length="5" minGap="2.5" maxSpeed="40" accel="3" decel="7" emergencyDecel="9" sigma="0" speedDev="0"
           emissionClass="HBEFA4/PC_petrol_Euro-6ab" color="30,80,220"/>
    <route id="main" edges="up acc down"/>
    <route id="onramp" edges="ramp acc down"/>
    <flow id="mainflow" type="human" route="main" begin="0" end="3600" vehsPerHour="5400" departLane="best"
          departSpeed="desired" departPos="base"/>
    <flow id="rampflow" type="human" route="onramp" begin="0" end="3600" vehsPerHour="900" departLane="best"
          departSpeed="desired" departPos="base"/>
</routes>
