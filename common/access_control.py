"""Who may publish what on the bus: Zenoh's own access control, made from the topic table.

With `[bus] certs_dir` set, every process joins the router over TLS with a certificate of the
project's CA (`hairbot certs`), its common name the process's role, and the router enforces the
rules below on what comes in from each role (ingress); everything may be delivered to any
certified process (egress). The table of publishers in `common.topics` is the one home of who
publishes what, so the rules cannot drift from it:

- a topic's publishers may put on its key; "any app" means every certified process (`arm/stop`:
  anyone may stop the arm), "every service" every role, "hairbot stroke" and "hairbot session" the terminal client;
- `path/request` and `session/request` are also queries: their publishers may query them, the
  planner alone answer;
- every certified process may subscribe and look for the others' liveliness tokens, and hold its
  own (`alive/ROLE`: no process can pass for another service on the page).

A process with a certificate of another CA, or none, is refused at the TLS handshake; one with a
valid certificate of another role has its puts on keys it does not own dropped by the router.
"""

from __future__ import annotations

from common import keys
from common.topics import TOPICS

# Certificate common names: the services, the terminal client, the recording replayer, other apps.
CLIENT, REPLAY, APP, ROUTER = "client", "replay", "app", "router"
SERVICES = ("camera_kinect", "segmenter", "planner", "trajectory", "arm_jaco", "ui_bridge")
ROLES = (*SERVICES, CLIENT, REPLAY, APP)
_NAMES = {"hairbot stroke": (CLIENT,), "hairbot session": (CLIENT,), "any app": ROLES, "every service": SERVICES, "replay": (REPLAY,)}
QUERY_TOPICS = {"path/request": "planner", "session/request": "planner"}  # served as queries too, answered by this role


def publishers(topic_name: str) -> tuple[str, ...]:
    """The roles that may put on a topic."""
    roles: list[str] = []
    for who in TOPICS[topic_name].publishers:
        roles += _NAMES.get(who, (who,))
    return tuple(dict.fromkeys(roles))


def acl_config(prefix: str = "") -> dict:
    """The router's `access_control` section: deny by default, then what each role may send."""
    def key(name: str) -> str:
        return keys.key(name, prefix)

    everything = f"{keys.validate_prefix(prefix)}/**" if prefix else "**"
    rules = [
        {"id": "everyone", "permission": "allow", "flows": ["ingress", "egress"],
         "messages": ["declare_subscriber", "declare_liveliness_subscriber", "liveliness_query"],
         "key_exprs": [everything]},
        {"id": "delivery", "permission": "allow", "flows": ["egress"], "messages": ["put", "query", "reply", "liveliness_token"],
         "key_exprs": [everything]},
    ]
    policies = [{"rules": ["everyone", "delivery"], "subjects": ["certified"]}]
    subjects = [{"id": "certified", "cert_common_names": list(ROLES)}]
    for role in ROLES:
        owned = [key(name) for name in TOPICS if role in publishers(name)]
        queried = [key(name) for name in QUERY_TOPICS if role in publishers(name)]
        answered = [key(name) for name, server in QUERY_TOPICS.items() if server == role]
        role_rules = []
        for rule_id, messages, exprs in ((f"{role} puts", ["put"], owned), (f"{role} queries", ["query"], queried),
                                         (f"{role} is alive", ["liveliness_token"], [keys.liveliness_key(role, prefix)]),
                                         (f"{role} answers", ["declare_queryable", "reply"], answered)):
            if exprs:
                rules.append({"id": rule_id, "permission": "allow", "flows": ["ingress"], "messages": messages, "key_exprs": exprs})
                role_rules.append(rule_id)
        if role_rules:
            subjects.append({"id": role, "cert_common_names": [role]})
            policies.append({"rules": role_rules, "subjects": [role]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects, "policies": policies}
