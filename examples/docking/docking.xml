<root BTCPP_format="4" main_tree_to_execute="Dock">
  <!-- IIBT decides with this example's task model "dock" (dock.task.json);
       AtDock and Beacon are this example's own leaves (src/lib.rs) -->
  <BehaviorTree ID="Dock">
    <Sequence>
      <IIBT task="dock" timeout_ms="3000"/>
      <AtDock/>
      <Beacon message="docked"/>
    </Sequence>
  </BehaviorTree>
</root>
