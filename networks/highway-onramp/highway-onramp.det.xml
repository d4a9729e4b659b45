<additional>
    <!-- induction loops (E1) on every main-road lane: 1000 m and 2000 m upstream of the merge's start (2500 m),
         and 700 m past the end of the acceleration lane; counts and speeds every 60 s into detectors.xml -->
    <inductionLoop id="up1000_0" lane="up_0" pos="1500" period="60" file="detectors.xml"/>
    <inductionLoop id="up1000_1" lane="up_1" pos="1500" period="60" file="detectors.xml"/>
    <inductionLoop id="up1000_2" lane="up_2" pos="1500" period="60" file="detectors.xml"/>
    <inductionLoop id="up2000_0" lane="up_0" pos="500" period="60" file="detectors.xml"/>
    <inductionLoop id="up2000_1" lane="up_1" pos="500" period="60" file="detectors.xml"/>
    <inductionLoop id="up2000_2" lane="up_2" pos="500" period="60" file="detectors.xml"/>
    <inductionLoop id="down_0" lane="down_0" pos="700" period="60" file="detectors.xml"/>
    <inductionLoop id="down_1" lane="down_1" pos="700" period="60" file="detectors.xml"/>
    <inductionLoop id="down_2" lane="down_2" pos="700" period="60" file="detectors.xml"/>
</additional>
