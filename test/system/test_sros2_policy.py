"""config/sros2/policy.xml names exactly the topics and services the running nodes create:
every one they create is in it, and nothing else is. (DDS Security is compiled out of this
Fast DDS build, so the policy cannot be enforced here; docs/safety.md says how a robot PC
with sros2 does.)"""
import xml.etree.ElementTree as ET

import pytest

from test.support.paths import REPO
from test.support.rosutil import NodeProcess, TestNode

POLICY = REPO / 'config' / 'sros2' / 'policy.xml'
NAMESPACE = '/gripper'
NODES = {
    'gripper_driver': ('gripper_driver.node', {}, 'driving'),
    # the shipped hybrid model, which reads the servos: the estimator's widest subscription
    'force_estimator': ('force_estimator.node',
                        {'method': 'hybrid', 'model_path': str(REPO / 'models' / 'taislab_4f_compliant_hybrid.npz')},
                        'estimating the interaction wrench'),
    'compliance_controller': ('compliance_controller.node', {}, 'compliance controller ready'),
    'grip_controller': ('grip_controller.node', {}, 'grip controller ready'),
}
# ROS 2's own per-node endpoints that are not the node's choice: the hidden ones the client
# library adds (none here); everything else, rosout and the parameter services included, is
# in the policy.


def resolve(name: str, ns: str, node: str) -> str:
    if name.startswith('/'):
        return name
    if name.startswith('~/'):
        return f'{ns.rstrip("/")}/{node}/{name[2:]}'
    return f'{ns.rstrip("/")}/{name}'


def policy_of(path=POLICY) -> dict:
    """{node: {'publish': set, 'subscribe': set, 'reply': set, 'request': set}} of resolved names."""
    root = ET.parse(path).getroot()
    profiles = {}
    for profile in root.iter('profile'):
        ns, node = profile.get('ns'), profile.get('node')
        rules = profiles.setdefault(node, {'publish': set(), 'subscribe': set(), 'reply': set(),
                                           'request': set()})
        for group in profile:
            kind = 'topic' if group.tag == 'topics' else 'service'
            for verb in (('publish', 'subscribe') if kind == 'topic' else ('reply', 'request')):
                if group.get(verb) == 'ALLOW':
                    rules[verb] |= {resolve(e.text.strip(), ns, node) for e in group.iter(kind)}
    return profiles


def graph_of(tn: TestNode, node: str) -> dict:
    g = tn.node
    return {
        'publish': {n for n, _ in g.get_publisher_names_and_types_by_node(node, NAMESPACE)},
        'subscribe': {n for n, _ in g.get_subscriber_names_and_types_by_node(node, NAMESPACE)},
        'reply': {n for n, _ in g.get_service_names_and_types_by_node(node, NAMESPACE)},
        'request': {n for n, _ in g.get_client_names_and_types_by_node(node, NAMESPACE)},
    }


@pytest.fixture(scope='module')
def running():
    procs = [NodeProcess(module, params) for module, params, _ in NODES.values()]
    try:
        for proc, (_, _, ready) in zip(procs, NODES.values()):
            assert proc.wait_for_output(ready, 30), proc.text()
        with TestNode('policy_probe') as tn:
            def complete():
                try:
                    return all(graph_of(tn, node)['reply'] for node in NODES)
                except Exception:   # a node not discovered yet
                    return False
            assert tn.wait_until(complete, 20)
            tn.wait_until(lambda: False, 1.0)     # the last endpoints of each node discovered
            yield {node: graph_of(tn, node) for node in NODES}
    finally:
        for proc in procs:
            assert proc.stop() == 0, proc.text()


@pytest.mark.parametrize('node', NODES)
def test_the_policy_holds_exactly_what_the_node_creates(running, node):
    policy = policy_of()[node]
    for verb in ('publish', 'subscribe', 'reply', 'request'):
        assert running[node][verb] == policy[verb], (verb, running[node][verb] ^ policy[verb])


def test_the_operator_may_call_only_services_that_exist():
    policy = policy_of()
    served = set().union(*(policy[node]['reply'] for node in NODES))
    assert policy['operator']['request'] and policy['operator']['request'] <= served
    assert not policy['operator']['publish'] & {'/gripper/interaction_wrench', '/gripper/twist_cmd',
                                                '/gripper/contact_forces', '/gripper/grip_cmd',
                                                '/gripper/enabling_device', '/gripper/protective_stop'}


def test_only_the_hand_guiding_device_may_publish_the_enabling_device_and_the_stop():
    guarded = {'/gripper/enabling_device', '/gripper/protective_stop'}
    publishers = {node for node, rules in policy_of().items() if rules['publish'] & guarded}
    assert publishers == {'hand_guiding_device'}
    assert policy_of()['hand_guiding_device']['publish'] == guarded
    assert guarded <= policy_of()['compliance_controller']['subscribe']


def test_the_policy_is_installed():
    setup = (REPO / 'setup.py').read_text()
    assert "config/sros2/*.xml" in setup
