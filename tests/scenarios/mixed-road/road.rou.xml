<routes>
    <!-- two vehicle classes in one distribution, as SUMO users write demand -->
    <vTypeDistribution id="mix">
        <vType id="passenger" vClass="passenger" probability="0.75" length="5" minGap="2.5" maxSpeed="40"
               accel="2.6" decel="4.5" sigma="0.5"/>
        <vType id="truck" vClass="truck" probability="0.25" length="12" minGap="3" maxSpeed="23"
               accel="1.3" decel="4" sigma="0.5"/>
    </vTypeDistribution>
    <route id="main" edges="in out"/>
    <flow id="f" type="mix" route="main" begin="0" end="100" vehsPerHour="1800" departLane="best"
          departSpeed="max"/>
</routes>
