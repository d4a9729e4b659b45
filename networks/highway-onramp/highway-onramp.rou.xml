<routes>
    <!-- human drivers (driven by the OVM when a [[types]] entry says so) and the vType drawn CAVs get.
         Lane changing (SUMO's LC2013) is livelier than SUMO's defaults: with the defaults the right lane, the one
         the ramp merges into, jams alone while lanes 1 and 2 flow at 30 m/s (2 changes between main lanes in
         500 s); lcSpeedGainLookahead (anticipate a slowdown 5 s ahead), lcSpeedGain (leave a slower lane more
         eagerly), lcKeepRight (less pull back to the right lane) and lcAssertive (accept tighter gaps) let drivers
         leave the merge lane, so the congestion and its waves spread over lanes 0 and 1 -->
    <vType id="human" length="5" minGap="2.5" maxSpeed="40" accel="3" decel="7" emergencyDecel="9" sigma="0.5" speedDev="0"
           lcSpeedGain="5" lcKeepRight="0.1" lcSpeedGainLookahead="5" lcAssertive="1.5"
           emissionClass="HBEFA4/PC_petrol_Euro-6ab" color="150,150,150"/>
    <vType id="cav" length="5" minGap="2.5" maxSpeed="40" accel="3" decel="7" emergencyDecel="9" sigma="0" speedDev="0"
           lcSpeedGain="5" lcKeepRight="0.1" lcSpeedGainLookahead="5" lcAssertive="1.5"
           emissionClass="HBEFA4/PC_petrol_Euro-6ab" color="30,80,220"/>
    <route id="main" edges="up acc down"/>
    <route id="onramp" edges="ramp acc down"/>
    <!-- 5700 veh/h on the main road (1900 per lane: free flow at ~29.8 m/s with the OVM) and 1200 veh/h on the
         ramp: the 3100 veh/h the merge lane gets exceed one lane's OVM capacity (~2300 veh/h at 21 m/s), the
         merge breaks down from ~190 s and stop-and-go waves run upstream at ~-18 km/h.
         Poisson arrivals (period="exp(rate)", rate in veh/s: exponential headways), so SUMO's seed draws another
         realisation of the demand. departSpeed="max": inserted at the fastest safe speed, so vehicles still enter
         once a wave reaches the entrance -->
    <flow id="mainflow" type="human" route="main" begin="0" end="3600" period="exp(1.583333)" departLane="best"
          departSpeed="max" departPos="base"/>
    <flow id="rampflow" type="human" route="onramp" begin="0" end="3600" period="exp(0.333333)" departLane="best"
          departSpeed="max" departPos="base"/>
</routes>
