string[] names

string[] prefixes
