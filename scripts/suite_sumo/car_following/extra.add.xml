<additional>
    <variableSpeedSign id="vss" lanes="e2_0">
        <step time="0" speed="8"/>
    </variableSpeedSign>
</additional>
