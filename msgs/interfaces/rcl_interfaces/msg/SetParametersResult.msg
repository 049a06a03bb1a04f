bool successful

string reason
