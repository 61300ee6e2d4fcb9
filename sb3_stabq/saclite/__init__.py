from sb3_stabq.saclite.policies import (
    CNFPolicy,
    CnnCNFPolicy,
    CnnPolicy,
    CnnVQLPolicy,
    MlpPolicy,
    MultiInputCNFPolicy,
    MultiInputPolicy,
    MultiInputVQLPolicy,
    SACLitePolicy,
    VQLPolicy,
)
from sb3_stabq.saclite.saclite import SACLite, SACLiteThesis

__all__ = [
    "CNFPolicy",
    "CnnCNFPolicy",
    "CnnPolicy",
    "CnnVQLPolicy",
    "MlpPolicy",
    "MultiInputCNFPolicy",
    "MultiInputPolicy",
    "MultiInputVQLPolicy",
    "SACLite",
    "SACLitePolicy",
    "SACLiteThesis",
    "VQLPolicy",
]
