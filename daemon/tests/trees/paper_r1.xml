<?xml version="1.0" encoding="UTF-8"?>
<!-- The shape of the paper's R1 IIBT tree (section 6.2): 1 Sequence, 1 Fallback, 1 Condition, 3 Actions, depth 3. -->
<root BTCPP_format="4" main_tree_to_execute="R1">
  <BehaviorTree ID="R1">
    <Sequence>
      <Fallback>
        <IsReached goal="A"/>
        <IIBT name="IsHolding(Bottle)" task="holding"/>
      </Fallback>
      <IIBT name="IsPlaced(Bottle,Plate)" task="placing"/>
      <MoveTo goal="C"/>
    </Sequence>
  </BehaviorTree>
  <TreeNodesModel>
    <Condition ID="IsReached"><input_port name="goal">where</input_port></Condition>
    <Action ID="MoveTo"><input_port name="goal">where to</input_port></Action>
  </TreeNodesModel>
</root>
