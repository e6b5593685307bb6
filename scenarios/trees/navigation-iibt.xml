<?xml version="1.0"?>
<!-- Paper section 5.1, Fig. (b): one IIBT node chooses the goal, the path and
     the arrival step of every robot by minimising expected free energy. -->
<root BTCPP_format="4" main_tree_to_execute="Navigate">
  <BehaviorTree ID="Navigate">
    <IIBT task="navigate"/>
  </BehaviorTree>
</root>
